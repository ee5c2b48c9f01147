"""The FMUs as a tool user meets them: every built FMU (pythonfmu, native FMI 2.0 and 3.0) has a
DefaultExperiment, a unit on every Real and a generated documentation/index.html whose variables table
is its modelDescription.xml; the plant and the controller coupled with their defaults only (nothing set
but the connections, the reference input and the default experiment) track without chattering, in
pneucosim's master and in fmpy.ssp's, where the paper's delta, one setting away, chatters.
"""
import copy
import html
import re
import zipfile
from html.parser import HTMLParser

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import pneucosim
from support.paths import ROOT
from pneucosim.config import scenario
from pneucosim.cosim.metrics import RING_DECAY, OnlineMetrics, chattering
from pneucosim.export import ssp
from pneucosim.builtin.build import BUILTIN, UNITS
from pneucosim.fmu_src import cylinder, smc

KINDS = ("fmu_dir", "native_fmu_dir", "native3_fmu_dir")
REAL = ("Real", "Float64")


class Page(HTMLParser):
    """The h2 ids and the tables (header, rows of cell texts) of an HTML page."""

    def __init__(self, text):
        super().__init__()
        self.ids, self.tables, self._cell = [], [], None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        if tag == "h2":
            self.ids.append(dict(attrs).get("id"))
        elif tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _fmus(request, kind):
    folder = request.getfixturevalue(kind)
    return [folder / f"{name}.fmu" for name in BUILTIN]


def _cell(value):
    return "" if value is None else str(value)


@pytest.mark.parametrize("kind", KINDS)
def test_every_fmu_has_a_default_experiment_and_a_unit_on_every_real(request, kind):
    for path in _fmus(request, kind):
        assert validate_fmu(str(path)) == [], path
        md = read_model_description(str(path))
        exp = md.defaultExperiment
        assert (float(exp.startTime), float(exp.stepSize)) == (0.0, 1e-3), path
        assert float(exp.stopTime) >= 6.0, path  # a step and back on the rig; 2.5 periods of r on the plant
        defined = {u.name for u in md.unitDefinitions}
        bare = [v.name for v in md.modelVariables if v.type in REAL and not v.unit]
        assert bare == [] and {v.unit for v in md.modelVariables if v.unit} <= defined <= set(UNITS), path


@pytest.mark.parametrize("kind", KINDS)
def test_fmpy_simulates_each_fmu_over_its_default_experiment(request, kind):
    """simulate_fmu with no arguments runs [0, stopTime]; fmpy keeps at most 1000 output intervals (16 ms
    over 10 s), output_interval = stepSize steps at 1 ms. The pythonfmu rig (11 s) is left to the C kinds."""
    from fmpy import simulate_fmu
    for path in _fmus(request, kind):
        if kind == "fmu_dir" and path.stem == "PneumaticRig":
            continue
        exp = read_model_description(str(path)).defaultExperiment
        result = simulate_fmu(str(path))
        assert (result["time"][0], result["time"][-1]) == (0.0, float(exp.stopTime)), path
        fine = simulate_fmu(str(path), stop_time=0.1, output_interval=float(exp.stepSize))
        assert np.allclose(np.diff(fine["time"]), 1e-3, rtol=1e-9), path


@pytest.mark.parametrize("kind", KINDS)
def test_the_documentation_inside_each_fmu_is_its_model_description(request, kind):
    for path in _fmus(request, kind):
        with zipfile.ZipFile(path) as z:
            page = Page(z.read("documentation/index.html").decode("utf-8"))
        md = read_model_description(str(path))
        assert page.ids == ["model", "fmu", "defaults", "units", "variables"], path
        header, *rows = page.tables[-1]
        assert header == ["name", "causality", "variability", "type", "unit", "start", "description", "vr"]
        assert rows == [[_cell(c) for c in (v.name, v.causality, v.variability, v.type, v.unit, v.start,
                                             v.description, v.valueReference)] for v in md.modelVariables], path
        units = page.tables[-2][1:]
        assert [u[0] for u in units] == [u.name for u in md.unitDefinitions], path
        text = z_text(path)
        assert smc.DELTA_RULE in text and f"stopTime = {md.defaultExperiment.stopTime}" in text
        assert "M(y)·ÿ + F(M, ẏ) = gain·(u + d(t, y))" in text or md.modelName != "PneumaticCylinder"
        assert "u = −(1/q1)·sat(S/δ)·w" in text or md.modelName != "SlidingModeController"


def z_text(path):
    """The page's text with the entities resolved (the tags left in)."""
    with zipfile.ZipFile(path) as z:
        return html.unescape(z.read("documentation/index.html").decode("utf-8"))


def test_delta_starts_clean_at_1_ms_and_the_papers_value_is_one_setting_away(fmu_dir):
    from pneucosim.analysis.theory import theory
    md = read_model_description(str(fmu_dir / "SlidingModeController.fmu"))
    delta = next(v for v in md.modelVariables if v.name == "delta")
    assert float(delta.start) == smc.START_CONTROLLER.delta == 25.0 and smc.PAPER_CONTROLLER.delta == 0.005
    assert smc.START_CONTROLLER._replace(delta=0.005) == smc.PAPER_CONTROLLER
    assert "h < delta/6900 s" in delta.description
    sine = lambda t: np.sin(0.5 * np.pi * t)  # noqa: E731
    for h in (1e-4, 1e-3):  # the rule's 6900 is the frozen delta_min(h) of the paper's loop, rounded up
        frozen = theory.delta_min_theory(h, cylinder.PAPER_CYLINDER, smc.START_CONTROLLER, "gauss-seidel", sine,
                                         (0.0, 8.0), start=0.0)
        delayed = theory.delta_min_theory(h, cylinder.PAPER_CYLINDER, smc.START_CONTROLLER, "jacobi", sine,
                                          (0.0, 8.0), start=0.0)
        assert 0.98 * 6900 * h < frozen < 6900 * h and 0.98 * 13800 * h < delayed < 13800 * h, (h, frozen, delayed)
    assert smc.START_CONTROLLER.delta > 13800 * 1e-3  # clean at 1 ms with either coupling


def test_the_units_without_a_physical_unit_are_named_in_model_md(fmu_dir):
    section = (ROOT / "docs" / "model.md").read_text().split("## Units\n", 1)[1].split("\n## ", 1)[0]
    named = set(re.findall(r"`([A-Za-z_0-9]+)`", section)) | {f"y{i}" for i in range(1, 17)}
    for name in BUILTIN:
        md = read_model_description(str(fmu_dir / f"{name}.fmu"))
        missing = [v.name for v in md.modelVariables if v.unit in ("1", "mN", "mm/s2", "s/mm", "1/mm")
                   and v.name not in named]
        assert missing == [], name


def _defaults_only(path):
    """The plant and the controller with no parameter set: connections, the paper's reference input r and
    the FMUs' own DefaultExperiment; Gauss-Seidel [controller, plant], the loop without delay."""
    exp = read_model_description(str(path / "SlidingModeController.fmu")).defaultExperiment
    return {"name": "defaults",
            "master": {"algorithm": "gauss-seidel", "order": ["controller", "plant"], "step": float(exp.stepSize),
                       "start_time": float(exp.startTime), "stop_time": float(exp.stopTime)},
            "fmus": {"controller": {"fmu": str(path / "SlidingModeController.fmu")},
                     "plant": {"fmu": str(path / "PneumaticCylinder.fmu")}},
            "connections": [["plant.y", "controller.y"], ["plant.v", "controller.v"], ["controller.u", "plant.u"]],
            "signals": {"controller.r": {"type": "sine", "amplitude": 1.0, "frequency": 0.25}},
            "output": {"interval": 1e-2, "variables": ["plant.y", "controller.u", "controller.e"]},
            "metrics": {"transient": 4.0}}


@pytest.mark.parametrize("kind", KINDS)
def test_the_defaults_track_without_chattering_and_the_papers_delta_chatters(request, kind):
    raw = _defaults_only(request.getfixturevalue(kind))
    clean = pneucosim.run(raw, plot=False).metrics
    assert clean["chattering"] is False and clean["max_abs_error_after_transient"] < 0.05
    paper = pneucosim.run(raw, set={"controller.delta": smc.PAPER_CONTROLLER.delta}, plot=False).metrics
    assert paper["chattering"] is True and paper["tv_u_per_s"] > 1e3 * clean["tv_u_per_s"]


def _fmpy_ssp_metrics(raw, fmu_dir, tmp_path, delta=None):
    """fmpy.ssp's run (Jacobi, its own master) of the exported system, judged by pneucosim's metric."""
    from fmpy.ssp.simulation import simulate_ssp
    raw = copy.deepcopy(raw)
    for fmu in raw["fmus"].values():
        fmu["fmu"] = fmu["fmu"].rsplit("/", 1)[1][:-4]  # the built-in names: export copies them from fmu_dir
    if delta is not None:
        raw["fmus"]["controller"]["parameters"] = {"delta": delta}
    path = ssp.export(scenario.parse(raw), tmp_path / f"defaults-{delta}.ssp", fmu_dir)
    options = ssp.fmpy_options(path)
    given = {p.name.split(".", 1)[0] for p in options["parameter_set"].parameters}
    assert given == ({"source_controller_r"} if delta is None else {"source_controller_r", "controller"})
    result = simulate_ssp(str(path), **options)
    d = delta or smc.START_CONTROLLER.delta
    m = OnlineMetrics(4.0, ring_decay=RING_DECAY)
    for t, e, u, S in zip(result["time"], result["controller.e"], result["controller.u"], result["controller.S"]):
        m.update(t, e, u, S, d)
    out = m.result()
    return out, chattering(out["s_burst_undamped"], out["s_cycle_changes"])


def test_fmpy_ssp_runs_the_defaults_without_chattering(fmu_dir, tmp_path):
    raw = _defaults_only(fmu_dir)
    raw["master"].update(algorithm="jacobi")
    raw["master"].pop("order")
    clean, clean_chatters = _fmpy_ssp_metrics(raw, fmu_dir, tmp_path)
    paper, paper_chatters = _fmpy_ssp_metrics(raw, fmu_dir, tmp_path, smc.PAPER_CONTROLLER.delta)
    assert clean_chatters is False and paper_chatters is True
    assert clean["max_abs_error_after_transient"] < 0.05 < paper["max_abs_error_after_transient"]
