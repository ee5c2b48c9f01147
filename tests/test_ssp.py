"""SSP export, the SignalSource FMU and the shared signal formulas.

The exported archive is checked against the SSP 1.0 schemas and run in fmpy.ssp's Jacobi master,
which must reproduce pneucosim's Jacobi run of the same scenario to 1e-9 in y and u (its rows are
recorded at the start of each step with the values after it, so fmpy row k is pneucosim's t_(k+1)).
"""
import copy
import math
import zipfile

import numpy as np
import pytest
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd

from pneucosim.cli import main
from pneucosim.config import scenario, yamlio
from pneucosim.config.signals import make_signal, source_parameters
from pneucosim.cosim.recorder import read_trace
from pneucosim.cosim.runner import run
from pneucosim.errors import FMUError, ScenarioError
from pneucosim.builtin import build as fmus
from pneucosim.export import ssp
from pneucosim.fmi.instance import FMUInstance
from pneucosim.fmi.model import model_info

pytestmark = pytest.mark.integration

H, STOP = 1e-3, 1.0  # fmpy's accumulated time reaches 1.0000000000000007 after 1000 steps: same grid
SIGNALS = {  # each is 0 at t = 0 (see test_fmpy_feeds_zero_to_every_input_at_the_first_step)
    "sine": {"type": "sine", "amplitude": 1.0, "frequency": 0.25},
    "pulse": {"type": "pulse", "low": 0, "high": 5, "width": 0.3, "period": 0.6, "start": 0.1},
    "table": {"type": "table", "points": [[0, 0], [0.25, 3], [0.5, -2], [0.8, 1]], "interpolation": "linear"},
    "step": {"type": "step", "time": 0.3, "after": 4},
}
SPECS = list(SIGNALS.values()) + [
    {"type": "constant", "value": 2.5},
    {"type": "sine", "amplitude": 2, "omega": 3, "phase": 0.5, "offset": 1},
    {"type": "table", "points": [[0.2, 1], [0.25, 3], [0.5, -2]]},
    {"type": "pulse", "low": -1, "high": 2, "width": 0.004, "period": 0.01},
]


def _scenario(raw, signal, algorithm="jacobi"):
    raw = copy.deepcopy(raw)
    raw["master"].update(algorithm=algorithm, step=H, stop_time=STOP)
    raw["master"].pop("order")
    raw["signals"]["controller.r"] = signal
    return raw


def _trace(raw, out):
    run(scenario.parse(raw), out, plot=False)
    return read_trace(out / "trace.csv")


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir, tmp_path_factory):
    from support.paths import PAPER_RAW
    path = tmp_path_factory.mktemp("ssp") / "paper.ssp"
    return ssp.export(scenario.parse(_scenario(PAPER_RAW, SIGNALS["sine"])), path, fmu_dir)


def test_export_is_valid_against_the_ssp_1_0_schemas(paper_ssp):
    assert ssp.validate(paper_ssp) == []
    ssd = read_ssd(str(paper_ssp), validate=True)  # fmpy's own validation of the SSD and the SSV
    with zipfile.ZipFile(paper_ssp) as z:
        names = set(z.namelist())
    assert names == {"SystemStructure.ssd", "resources/controller.ssv", "resources/source_controller_r.ssv",
                     "resources/PneumaticCylinder.fmu", "resources/SlidingModeController.fmu",
                     "resources/SignalSource.fmu"}  # the plant has no parameters: no binding
    controller, plant, source = ssd.system.elements
    assert (controller.name, plant.name, source.name) == ("controller", "plant", "source_controller_r")
    assert not plant.parameterBindings and not ssd.system.parameterBindings
    links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    assert ("source_controller_r", "y", "controller", "r") in links and len(links) == 4
    sets = {c.name: c.parameterBindings[0].parameterValues[0] for c in (controller, source)}
    assert {s.name for s in sets.values()} == {"test"}  # one set name: `ecos --parameterSet test`
    values = {c: {p.name: p.value for p in s.parameters} for c, s in sets.items()}
    assert values["controller"] == {"delta": "25.0", "law": "0"}
    assert values["source_controller_r"]["kind"] == "1"
    assert float(values["source_controller_r"]["omega"]) == 0.5 * math.pi
    kinds = {c.name: c.kind for c in controller.connectors}
    assert kinds == {"y": "input", "v": "input", "r": "input", "u": "output", "ym": "output", "vm": "output",
                     "e": "output", "S": "output", "w": "output", "delta": "parameter", "law": "parameter"}


def test_validate_reports_a_broken_archive(paper_ssp, tmp_path):
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(paper_ssp) as zin, zipfile.ZipFile(broken, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            if not item.filename.endswith("SignalSource.fmu"):
                zout.writestr(item, data)
    problems = ssp.validate(broken)
    assert any("sideways" in p for p in problems)
    assert any("resources/SignalSource.fmu is not in the archive" in p for p in problems)


def test_the_same_scenario_gives_the_same_archive(paper_ssp, fmu_dir, tmp_path):
    from support.paths import PAPER_RAW
    again = ssp.export(scenario.parse(_scenario(PAPER_RAW, SIGNALS["sine"])), tmp_path / "a.ssp", fmu_dir)
    assert again.read_bytes() == paper_ssp.read_bytes()


@pytest.mark.parametrize("name", list(SIGNALS))
def test_fmpy_ssp_equals_the_pneucosim_jacobi_run(name, paper_raw, fmu_dir, tmp_path):
    raw = _scenario(paper_raw, SIGNALS[name])
    path = ssp.export(scenario.parse(raw), tmp_path / "s.ssp", fmu_dir)
    options = ssp.fmpy_options(path)
    assert (options["start_time"], options["stop_time"], options["step_size"]) == (0.0, STOP, H)
    result = simulate_ssp(str(path), **options)
    names, data = _trace(raw, tmp_path / "run")
    assert len(result) == len(data) - 1 == 1000
    assert np.max(np.abs(result["time"] - data[:-1, 0])) < 1e-12  # fmpy accumulates, pneucosim k*h
    for column in ("plant.y", "controller.u"):
        ours = data[1:, names.index(column)]
        assert np.max(np.abs(result[column] - ours)) <= 1e-9, column
        assert np.max(np.abs(ours)) > 0.1  # the loop moved
    k = np.arange(1, 1001)  # the source's output after step k-1 is r(t_k), bit for bit
    f = make_signal(SIGNALS[name], "s")
    assert list(result["source_controller_r.y"]) == [f(0.0 + i * H) for i in k]


def test_fmpy_feeds_zero_to_every_input_at_the_first_step(paper_raw, fmu_dir, tmp_path):
    """fmpy.ssp starts every connector at 0.0 and has no initial exchange: with r = 2 from t = 0 its
    run is pneucosim's run of r = 0 at t0 and 2 from t1 on (docs/ssp.md)."""
    raw = _scenario(paper_raw, {"type": "constant", "value": 2.0})
    path = ssp.export(scenario.parse(raw), tmp_path / "c.ssp", fmu_dir)
    result = simulate_ssp(str(path), **ssp.fmpy_options(path))
    names, same = _trace(raw, tmp_path / "same")
    names, late = _trace(_scenario(paper_raw, {"type": "step", "time": H, "before": 0, "after": 2.0}),
                         tmp_path / "late")
    y = names.index("plant.y")
    assert np.max(np.abs(result["plant.y"] - late[1:, y])) <= 1e-9
    assert np.max(np.abs(result["plant.y"] - same[1:, y])) > 1e-4


def test_export_refuses_events(paper_raw, fmu_dir, tmp_path):
    paper_raw["events"] = [{"time": 0.5, "set": {"plant.M0": 60.0}}]
    with pytest.raises(ScenarioError, match="SSP 1.0 has no timed events"):
        ssp.export(scenario.parse(paper_raw), tmp_path / "e.ssp", fmu_dir)
    assert not (tmp_path / "e.ssp").exists()


def test_cli_export_ssp(paper_raw, fmu_dir, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump(paper_raw))
    out = tmp_path / "out.ssp"
    assert main(["export-ssp", str(path), "-o", str(out), "--set", "controller.delta=30",
                 "--fmu-dir", str(fmu_dir)]) == 0
    assert str(out) in capsys.readouterr().out and ssp.validate(out) == []
    values = {p.name: p.value for p in ssp.fmpy_options(out)["parameter_set"].parameters}
    assert values["controller.delta"] == 30.0 and values["controller.law"] == 0
    paper_raw["events"] = [{"time": 0.5, "set": {"plant.M0": 60.0}}]
    path.write_text(yamlio.dump(paper_raw))
    assert main(["export-ssp", str(path), "-o", str(out), "--fmu-dir", str(fmu_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no timed events" in err[0]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s["type"])
def test_signal_source_alone_matches_make_signal(spec, fmu_dir):
    f = make_signal(spec, "s")
    info = model_info(fmu_dir / "SignalSource.fmu")
    t0, n = 0.05, 400
    for accumulate in (False, True):  # pneucosim's t0 + k*h, and fmpy.ssp's t += h
        inst = FMUInstance("source", info)
        inst.instantiate()
        try:
            for name, value in source_parameters(spec, "s").items():
                inst.set(name, value)
            inst.initialize(t0, t0 + n * H)
            port = inst.real_port(["y"])
            inst.get_reals(port)
            got, want, t = [port[1][0]], [f(t0)], t0
            for k in range(n):
                inst.do_step(t, H)
                inst.get_reals(port)
                got.append(port[1][0])
                want.append(f(t0 + (k + 1) * H))
                t = t + H if accumulate else t0 + (k + 1) * H
        finally:
            inst.free()
        assert got == want, accumulate


def test_signal_source_rejects_an_undefined_pulse(fmu_dir):
    inst = FMUInstance("source", model_info(fmu_dir / "SignalSource.fmu"))
    inst.instantiate()
    try:
        for name, value in {"kind": 3, "period": 1.0, "width": 2.0}.items():
            inst.set(name, value)
        inst.initialize(0.0, 1.0)
        with pytest.raises(FMUError, match="width must be in"):
            inst.do_step(0.0, H)
    finally:
        inst.free()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("name", ["sine", "pulse", "constant"])
def test_connected_signal_source_gives_the_master_side_trace(algorithm, name, paper_raw, fmu_dir, tmp_path):
    spec = SIGNALS.get(name, {"type": "constant", "value": 2.0})
    raw = _scenario(paper_raw, spec, algorithm)
    names, driven = _trace(raw, tmp_path / "driven")
    del raw["signals"]
    raw["fmus"]["reference"] = {"fmu": "SignalSource", "parameters": source_parameters(spec, "s")}
    raw["connections"].append(["reference.y", "controller.r"])
    raw["output"]["variables"].append("reference.y")
    connected_names, connected = _trace(raw, tmp_path / "connected")
    assert connected_names[:-1] == names
    assert np.array_equal(connected[:, :-1], driven)  # bit for bit
    f = make_signal(spec, "s")
    assert list(connected[:, -1]) == [f(t) for t in driven[:, 0]]


def test_signal_source_parameters_and_aliases(fmu_dir):
    assert source_parameters({"type": "step", "time": 1, "after": 3}, "s") == \
        {"kind": 2, "step_time": 1.0, "before": 0.0, "after": 3.0}
    table = source_parameters({"type": "table", "points": [[0, 1], [2, 5]], "interpolation": "linear"}, "s")
    assert table == {"kind": 4, "points": 2, "interpolation": 1, "t1": 0.0, "y1": 1.0, "t2": 2.0, "y2": 5.0}
    with pytest.raises(ScenarioError, match="at most 16 points, got 17"):
        source_parameters({"type": "table", "points": [[i, 0] for i in range(17)]}, "signals.c.r")
    assert fmus.ALIASES["SignalSource"]["kind"]["pulse"] == 3


def test_source_names_avoid_fmpy_prefix_matching():
    assert ssp._source_name(("controller", "r"), ["controller", "plant"]) == "source_controller_r"
    assert ssp._source_name(("controller", "r"), ["controller", "source"]) == "r_source_controller"
    assert ssp._source_name(("c", "r2"), ["c", "source_c_r"]) == "r2_source_c"
    assert ssp._source_name(("c", "r"), ["c", "s", "r"]) == "source_c_r"  # unavoidable: unique at least


def test_grid_time_snaps_accumulated_time_to_the_grid():
    from pneucosim.fmu_src.signal_math import grid_time
    t = 0.0
    for _ in range(2999):
        t += H
    assert t != 2999 * H and grid_time(0.0, t, H) == 3000 * H  # a pulse edge at 3.0 is seen at k = 3000
    assert grid_time(0.0, 0.9995, 0.0005) == 2000 * 0.0005  # any grid of the step in use
    assert grid_time(0.0, 0.9993, 0.0007) == 0.9993 + 0.0007  # a step ending off the grid: t + h
