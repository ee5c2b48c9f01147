"""Scenario parsing, validation messages and dotted overrides."""
import pytest

from pneucosim.config import scenario
from pneucosim.config.yamlio import loads
from pneucosim.errors import ScenarioError
from pneucosim.cosim import system


def test_every_shipped_scenario_parses():
    from support.paths import SCENARIOS
    for path in SCENARIOS.glob("*.yaml"):
        raw = loads(path.read_text())
        if "base" in raw:  # sweep files are checked in test_sweep
            continue
        s = scenario.read(path)
        assert s.description, f"{path.name} needs a description"


def test_exponent_without_dot_is_a_number():
    assert loads("a: 1e-3") == {"a": 0.001}


def test_duplicate_keys_are_rejected():
    with pytest.raises(ScenarioError, match="duplicate key 'step'"):
        loads("master: {step: 1, step: 2}")


@pytest.mark.parametrize("path,value,message", [
    ("colour", 1, r"^scenario\.colour: unknown key"),
    ("master.stpe", 1, r"^master\.stpe: unknown key \(did you mean 'step'\?\)"),
    ("master.step", "fast", r"^master\.step: expected a number, got a string 'fast'"),
    ("master.step", 0, r"^master\.step: must be > 0"),
    ("master.stop_time", -1, r"^master\.stop_time: must be > start_time"),
    ("master.algorithm", "gauss", r"^master\.algorithm: 'gauss' is not allowed \(did you mean 'gauss-seidel'\?\)"),
    ("master.order", ["plant"], r"^master\.order: must list every instance exactly once"),
    ("fmus.plant.fmuu", "x", r"^fmus\.plant\.fmuu: unknown key"),
    ("output.interval", 1e-5, r"^output\.interval: must be >= master\.step"),
    ("output.variables", ["plnt.y"], r"^output\.variables\[0\]: unknown instance 'plnt' \(did you mean 'plant'\?\)"),
    ("metrics.transient", 5.0, r"^metrics\.transient: must end before stop_time"),
    ("events", [{"time": 1}], r"^events\[0\]\.set: required key is missing"),
    ("signals", {"controller.r": {"type": "sine"}}, r"^signals\.controller\.r: a sine needs exactly one"),
    ("connections", [["plant.y"]], r"^connections\[0\]: expected \[source\.output, target\.input\]"),
])
def test_structural_errors_name_the_key_path(paper_raw, path, value, message):
    raw = scenario.set_path(paper_raw, path, value) if "." in path or path in scenario.SECTIONS \
        else {**paper_raw, path: value}
    with pytest.raises(ScenarioError, match=message):
        scenario.parse(raw)


@pytest.mark.integration
@pytest.mark.parametrize("override,message", [
    ("plant.M00=1", r"^fmus\.plant\.parameters\.M00: 'M00' is not a variable of PneumaticCylinder \(did you mean 'M0'\?\)"),
    ("plant.M0=heavy", r"^fmus\.plant\.parameters\.M0: 'heavy' is not allowed for M0; expected a Real number"),
    ("controller.law=2.5", r"^fmus\.controller\.parameters\.law: law is Integer, got float"),
    ("plant.u=1", None),
    ("plant.y=1", r"^fmus\.plant\.parameters\.y: y is output; only parameters and inputs can be set"),
    ("connections=[[controller.u, plant.v]]", r"^connections\[0\]\[1\]: plant\.v is output; only variables with causality 'input'"),
    ("connections=[[controller.y, plant.u]]", r"^connections\[0\]\[0\]: controller\.y is not an output"),
    ("events=[{time: 1, set: {plant.y0: 1}}]", r"^events\[0\]\.set\.plant\.y0: y0 is a fixed parameter"),
    ("events=[{time: 1, set: {controller.r: 1}}]", r"^events\[0\]\.set\.controller\.r: controller\.r is driven by signals"),
    ("metrics.error=plant.ee", r"^metrics\.error: 'ee' is not a variable of PneumaticCylinder"),
])
def test_model_errors_are_checked_against_the_model_description(paper_raw, override, message):
    s = scenario.parse(scenario.apply_override(paper_raw, override))
    if message is None:
        system.plan(s)
        return
    with pytest.raises(ScenarioError, match=message):
        system.plan(s)


def test_missing_fmu_file_is_named(paper_raw, tmp_path):
    s = scenario.parse(scenario.apply_override(paper_raw, "fmus.plant.fmu=missing.fmu"), base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"fmu 'missing.fmu': not a built-in model .* no such file"):
        system.plan(s)


def test_overrides_reach_sections_instances_and_dotted_keys(paper_raw):
    raw = paper_raw
    for item in ("master.step=1e-4", "controller.delta=0.5", "plant.M0=100",
                 "signals.controller.r.amplitude=2", "output.interval=1e-3"):
        raw = scenario.apply_override(raw, item)
    s = scenario.parse(raw)
    assert s.master.step == 1e-4
    assert dict(s.instance("controller").parameters)["delta"] == 0.5
    assert dict(s.instance("plant").parameters)["M0"] == 100
    assert dict(s.signals[0].spec)["amplitude"] == 2
    assert paper_raw["master"]["step"] == 1e-3  # the original is untouched


@pytest.mark.parametrize("item,message", [
    ("master.step", "expected KEY=VALUE"),
    ("nosuch.x=1", "'nosuch' is neither a section"),
    ("master.step.x=1", "'step' holds a number, not a mapping"),
])
def test_bad_overrides(paper_raw, item, message):
    with pytest.raises(ScenarioError, match=message):
        scenario.apply_override(paper_raw, item)


def test_resolved_scenario_round_trips(paper_raw):
    s = scenario.parse(paper_raw)
    again = scenario.parse(loads(__import__("pneucosim.config.yamlio", fromlist=["dump"]).dump(scenario.to_dict(s))))
    assert again.master == s.master and again.instances == s.instances and again.signals == s.signals


def test_boundary_scenario_starts_on_the_reference_orbit():
    """ym0, vm0 of boundary_paper.yaml are the steady-state sinusoid of the reference model at t0."""
    import cmath
    import math

    from support.paths import SCENARIOS
    s = scenario.read(SCENARIOS / "boundary_paper.yaml")
    ctl, plant = dict(s.instance("controller").parameters), dict(s.instance("plant").parameters)
    w, t0 = 0.5 * math.pi, s.master.start_time
    H = 64.0 / (64.0 - w * w + 1j * 16.0 * w)
    assert ctl["ym0"] == pytest.approx((H * cmath.exp(1j * w * t0)).imag, abs=1e-14)
    assert ctl["vm0"] == pytest.approx((1j * w * H * cmath.exp(1j * w * t0)).imag, abs=1e-14)
    assert (plant["y0"], plant["v0"]) == (ctl["ym0"], ctl["vm0"])
