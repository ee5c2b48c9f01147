"""Whole co-simulations on the native FMUs equal their reference bit for bit, for each FMI version: the
native FMI 2.0 FMUs against the pythonfmu FMUs, the native FMI 3.0 FMUs against the native FMI 2.0
ones (the `pair` fixture). Both couplings, dead time (none, fractional, whole steps), events, all four
laws (with the loop delay filled in or given, the estimator's options, a law switched by an event), the
plant's quantization, every signal kind (the master's and the SignalSource FMU's), both loops, a failing
step and a diverging plant; the PneumaticRig under the controller with its options (dead time, D/A,
sensor, y_offset) and an M0 event, and its failures. Then FMI 3.0 and FMI 2.0 FMUs mixed in one
system and `fmu:` naming an FMI 3.0 file."""
import copy

import numpy as np
import pytest

import pneucosim
from pneucosim.errors import FMUDivergenceError, FMUError

pytestmark = pytest.mark.integration
PAIRS = {  # FMI version -> (fixture of the native FMUs of that version, fixture of the FMUs they must equal)
    2: ("native_fmu_dir", "fmu_dir"),  # native FMI 2.0 against pythonfmu
    3: ("native3_fmu_dir", "native_fmu_dir"),  # native FMI 3.0 against native FMI 2.0
}
REFERENCE_KIND = {2: "pythonfmu", 3: "native"}
SET_REAL = {2: "fmi2SetReal", 3: "fmi3SetFloat64"}  # the function that sets a Real (Float64) input


@pytest.fixture(params=sorted(PAIRS), ids=lambda version: f"fmi{version}")
def pair(request):
    """(version, folder of the native FMUs of that version, folder of their reference FMUs)."""
    ours, theirs = PAIRS[request.param]
    return request.param, request.getfixturevalue(ours), request.getfixturevalue(theirs)


def bits(trace):
    """The trace as raw bits, column by column (nan equals nan only with the same bits)."""
    return {name: trace[name].view(np.uint64).tolist() for name in trace.dtype.names}


def both(pair, raw):
    """(result on the native FMUs of the pair's version, result on their reference) of the same scenario."""
    _, ours, theirs = pair
    return (pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=ours),
            pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=theirs))


def timeless(metrics):
    return {k: val for k, val in metrics.items() if k != "wall_time_s"}


def scenario(paper_raw, algorithm, law, dead_time, stop=1.5):
    raw = paper_raw
    raw["master"].update(algorithm=algorithm, stop_time=stop)
    if algorithm == "jacobi":
        raw["master"].pop("order", None)
    raw["fmus"]["controller"]["parameters"].update(law=law, delta=25.0 if law == "sat" else 1.0)
    raw["fmus"]["plant"]["parameters"]["dead_time"] = dead_time
    raw["output"]["variables"] += ["plant.M", "plant.F", "plant.d", "controller.w", "controller.vm"]
    raw["events"] = [{"time": 0.7, "set": {"controller.delta": 10.0, "plant.M1": 20.0}},
                     {"time": 1.1, "set": {"controller.c1": 3.0}}]
    return raw


def test_the_manifest_records_the_kind_and_the_fmi_version(pair, paper_raw):
    version = pair[0]
    ours, theirs = both(pair, scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=0.6))
    assert {f["kind"] for f in ours.manifest["fmus"].values()} == {"native"}
    assert {f["kind"] for f in theirs.manifest["fmus"].values()} == {REFERENCE_KIND[version]}
    assert {f["fmi_version"] for f in ours.manifest["fmus"].values()} == {f"{version}.0"}
    assert {f["fmi_version"] for f in theirs.manifest["fmus"].values()} == {"2.0"}
    assert ours.manifest["loop"] == "compiled" and ours.manifest["stopped_by"] is None


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("law", ["sat", "sign", "implicit", "equivalent"])
@pytest.mark.parametrize("dead_time", [0.0, 0.37e-3, 2e-3])
def test_traces_equal_bit_for_bit(pair, paper_raw, algorithm, law, dead_time):
    ours, theirs = both(pair, scenario(paper_raw, algorithm, law, dead_time))
    assert len(ours.trace) > 1000
    assert bits(ours.trace) == bits(theirs.trace)
    assert timeless(ours.metrics) == timeless(theirs.metrics)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("case", ["options", "quantized", "law event", "wrong delay"])
def test_sampling_aware_options_and_quantization_equal(pair, paper_raw, algorithm, case):
    raw = scenario(paper_raw, algorithm, "equivalent", 0.5e-3)
    ctl, plant = raw["fmus"]["controller"]["parameters"], raw["fmus"]["plant"]["parameters"]
    if case == "options":
        ctl.update(estimator_gain=0.37, u_max=150.0, M_nominal=41.0, gain_nominal=12.0)
    elif case == "quantized":
        plant.update(y_quantum=0.01, v_quantum=0.013, u_quantum=0.05)
    elif case == "law event":
        ctl["law"] = "sat"
        raw["events"].append({"time": 0.9, "set": {"controller.law": "equivalent"}})
        raw["events"].append({"time": 1.3, "set": {"controller.law": "implicit"}})
    else:
        ctl["loop_delay"] = 2.25
    ours, theirs = both(pair, raw)
    assert ours.manifest["filled_parameters"] == theirs.manifest["filled_parameters"]
    assert bits(ours.trace) == bits(theirs.trace)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_python_loop_gives_the_same_bits(pair, paper_raw, monkeypatch, algorithm):
    raw = scenario(paper_raw, algorithm, "sat", 0.37e-3, stop=0.8)
    compiled = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=pair[1])
    monkeypatch.setenv("PNEUCOSIM_KERNEL", "python")
    ours, theirs = both(pair, raw)
    assert ours.manifest["loop"] == "python"
    assert bits(ours.trace) == bits(theirs.trace) == bits(compiled.trace)


SOURCES = {
    "constant": {"kind": "constant", "value": 0.4},
    "sine": {"kind": "sine", "amplitude": 1.0, "omega": 1.5707963267948966, "phase": 0.1, "offset": -0.2},
    "step": {"kind": "step", "step_time": 0.25, "before": 0.0, "after": 0.8},
    "pulse": {"kind": "pulse", "low": -0.3, "high": 0.6, "period": 0.4, "width": 0.15, "start": 0.05},
    "table hold": {"kind": "table", "points": 4, "interpolation": "hold", "t1": 0.0, "y1": 0.0, "t2": 0.2, "y2": 0.5,
                   "t3": 0.6, "y3": -0.4, "t4": 0.9, "y4": 0.1},
    "table linear": {"kind": "table", "points": 3, "interpolation": "linear", "t1": 0.1, "y1": 0.0, "t2": 0.5,
                     "y2": 1.0, "t3": 0.8, "y3": -0.5},
}


@pytest.mark.parametrize("source", SOURCES)
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_signal_source_fmu_traces_equal(pair, paper_raw, source, algorithm):
    raw = scenario(paper_raw, algorithm, "sat", 0.0, stop=1.0)
    raw["signals"] = {}
    raw["fmus"]["source"] = {"fmu": "SignalSource", "parameters": SOURCES[source]}
    raw["connections"].append(["source.y", "controller.r"])
    if algorithm == "gauss-seidel":
        raw["master"]["order"] = ["source", "controller", "plant"]
    raw["output"]["variables"].append("source.y")
    ours, theirs = both(pair, raw)
    assert np.unique(ours.trace["source.y"]).size > (1 if source != "constant" else 0)
    assert bits(ours.trace) == bits(theirs.trace)


@pytest.mark.parametrize("kind", ["step", "pulse", "sine"])
def test_every_master_side_signal_kind(pair, paper_raw, kind):
    raw = scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=1.0)
    raw["signals"]["controller.r"] = {"step": {"type": "step", "time": 0.3, "before": 0.0, "after": 1.0},
                                      "pulse": {"type": "pulse", "low": 0.0, "high": 1.0, "period": 0.5, "width": 0.2},
                                      "sine": {"type": "sine", "amplitude": 0.5, "frequency": 1.0}}[kind]
    ours, theirs = both(pair, raw)
    assert bits(ours.trace) == bits(theirs.trace)


def failure(pair, raw):
    """(error on the native FMUs of the pair's version, error on their reference) of the same scenario."""
    errors = []
    for folder in pair[1:]:
        with pytest.raises(FMUError) as info:
            pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=folder)
        errors.append(info.value)
    return errors


def test_a_diverging_plant_fails_alike(pair, paper_raw):
    raw = scenario(paper_raw, "gauss-seidel", "sign", 0.0)
    raw["fmus"]["plant"]["parameters"].update(gain=1e300)
    raw["metrics"] = None
    ours, theirs = failure(pair, raw)
    assert type(ours) is type(theirs) is FMUDivergenceError
    assert (ours.function, ours.time, ours.status) == (f"fmi{pair[0]}DoStep", theirs.time, theirs.status)
    assert theirs.function == "fmi2DoStep" and ours.log[-1] == theirs.log[-1]


def test_a_bad_parameter_fails_alike(pair, paper_raw):
    raw = scenario(paper_raw, "jacobi", "sat", 0.0)
    raw["events"] = [{"time": 0.5, "set": {"controller.delta": -1.0}}]
    ours, theirs = failure(pair, raw)
    assert (ours.time, ours.status) == (theirs.time, theirs.status)
    assert pair[0] != 2 or ours.function == theirs.function
    assert ours.log[-1] == theirs.log[-1] == "ValueError: delta must be > 0, got -1.0"


RIG_CASES = {  # plant parameters of the rig's cases beside its baseline
    "baseline": {},
    "fractional dead time": {"dead_time": 0.37e-3},
    "whole-step dead time": {"dead_time": 2e-3},
    "12-bit D/A": {"dac_bits": 12},
    "sensor": {"v_from_y": True, "y_quantum": 0.01, "y_offset": 20.0},
    "quantized v": {"y_quantum": 0.01, "v_quantum": 0.5, "y_offset": -7.5, "dac_bits": 12, "dead_time": 0.37e-3},
}
RIG_STOP = {2: 0.3, 3: 1.0}  # FMI 2.0 runs the pythonfmu rig: about 0.13 ms per RK4 substep, a short run


def rig_scenario(paper_raw, algorithm, case, stop=0.3):
    """The rig under the sliding mode controller: a 50 mm pulse (up for 0.15 s), M0 = 30 kg, then 100 kg
    by an event at 0.15 s."""
    raw = paper_raw
    raw["master"].update(algorithm=algorithm, stop_time=stop)
    if algorithm == "jacobi":
        raw["master"].pop("order", None)
    raw["fmus"]["controller"]["parameters"].update(law="sat", delta=6000.0, p=500.0, c1=2.0, am1=64.0, am2=16.0,
                                                   bm=64.0)
    raw["fmus"]["plant"] = {"fmu": "PneumaticRig", "parameters": {"M0": 30.0, **RIG_CASES[case]}}
    raw["signals"]["controller.r"] = {"type": "pulse", "low": 0.0, "high": 50.0, "width": 0.15, "period": 6.0}
    raw["events"] = [{"time": 0.15, "set": {"plant.M0": 100.0}}]
    raw["output"]["variables"] += [f"plant.{n}" for n in ("p1", "p2", "F_p", "F_f", "opening1", "opening2", "M")]
    raw["metrics"] = {"transient": 0.1}
    return raw


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("case", RIG_CASES)
def test_rig_traces_equal_bit_for_bit(pair, paper_raw, algorithm, case):
    version, stop = pair[0], RIG_STOP[pair[0]]
    ours, theirs = both(pair, rig_scenario(paper_raw, algorithm, case, stop=stop))
    trace = ours.trace
    assert len(trace) == round(stop / 1e-3) + 1 and trace["plant.y"].max() > 10.0
    assert np.unique(trace["plant.M"]).tolist() == [30.0, 100.0]
    assert np.unique(trace["plant.opening1"]).size > 100  # the valves move
    assert {f["fmi_version"] for f in ours.manifest["fmus"].values()} == {f"{version}.0"}
    assert bits(ours.trace) == bits(theirs.trace)
    assert timeless(ours.metrics) == timeless(theirs.metrics)


def test_a_rig_without_bore_fails_alike(pair, paper_raw):
    """bore = 0 has no rest pressure (A1 = 0): the rig starts with y = nan, which the controller refuses
    at its first input, in both kinds (the same message but for the function's name); alone, the rig's first step reports a diverged state."""
    raw = rig_scenario(paper_raw, "gauss-seidel", "baseline")
    raw["fmus"]["plant"]["parameters"]["bore"] = 0.0
    raw["metrics"] = None
    ours, theirs = failure(pair, raw)
    assert (ours.function, ours.time, ours.status) == (SET_REAL[pair[0]], theirs.time, theirs.status)
    assert theirs.function == "fmi2SetReal"
    assert str(ours) == str(theirs).replace(theirs.function, ours.function)
    assert "'y' = nan: only finite values are allowed" in str(ours)
    raw["master"]["order"] = ["plant", "controller"]
    ours, theirs = failure(pair, raw)
    assert type(ours) is type(theirs) is FMUDivergenceError
    assert (ours.function, ours.time, ours.status) == (f"fmi{pair[0]}DoStep", theirs.time, theirs.status)
    assert theirs.function == "fmi2DoStep"
    assert ours.log[-1] == theirs.log[-1] == "ArithmeticError: rig state diverged in the step from t=0: x=nan, " \
                                             "v=nan, p1=nan, p2=nan"


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fmi3_and_fmi2_fmus_mixed(native3_fmu_dir, native_fmu_dir, paper_raw, algorithm):
    """The plant as FMI 3.0 (by its file), the controller as FMI 2.0 (by fmi_version), one system."""
    raw = scenario(paper_raw, algorithm, "sat", 2e-3, stop=1.0)
    mixed = copy.deepcopy(raw)
    mixed["fmus"]["plant"]["fmu"] = str(native3_fmu_dir / "PneumaticCylinder.fmu")
    mixed["fmus"]["controller"]["fmi_version"] = 2
    result = pneucosim.run(mixed, plot=False, fmu_dir=native_fmu_dir)
    assert {n: f["fmi_version"] for n, f in result.manifest["fmus"].items()} == {"plant": "3.0", "controller": "2.0"}
    two = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native_fmu_dir)
    assert bits(result.trace) == bits(two.trace)


def test_fmi_version_3_from_the_scenario(native3_fmu_dir, tmp_path, paper_raw):
    """master.fmi_version: 3 takes an FMI 3.0 build: the folder's own, else one made in native-fmi3/."""
    raw = scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=0.6)
    raw["master"]["fmi_version"] = 3
    here = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir)
    assert all(f["path"].startswith(str(native3_fmu_dir)) for f in here.manifest["fmus"].values())
    pneucosim.build(tmp_path, native=True)  # an FMI 2.0 folder: FMI 3.0 goes beside it
    there = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=tmp_path)
    assert all(f["path"].startswith(str(tmp_path / "native-fmi3")) and f["fmi_version"] == "3.0"
               for f in there.manifest["fmus"].values())
    assert bits(here.trace) == bits(there.trace)
    raw["master"]["fmu_kind"] = "python"
    with pytest.raises(pneucosim.errors.ScenarioError, match="master: fmi_version 3 needs kind native or auto"):
        pneucosim.run(raw, plot=False, fmu_dir=tmp_path)
