"""Whole co-simulations on the native FMUs equal those on the pythonfmu FMUs bit for bit: both couplings,
dead time (none, fractional, whole steps), events, all four laws (with the loop delay filled in or given,
the estimator's options, a law switched by an event), the plant's quantization, every signal kind (the master's and the
SignalSource FMU's), a failing step and a diverging plant; the PneumaticRig under the controller with
its options (dead time, D/A, sensor, y_offset) and an M0 event, and its failures."""
import copy

import numpy as np
import pytest

import pneucosim
from pneucosim.errors import FMUDivergenceError, FMUError

pytestmark = pytest.mark.integration


def bits(trace):
    """The trace as raw bits, column by column (nan equals nan only with the same bits)."""
    return {name: trace[name].view(np.uint64).tolist() for name in trace.dtype.names}


def both(native_fmu_dir, fmu_dir, raw):
    """(native result, pythonfmu result) of the same scenario."""
    return (pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native_fmu_dir),
            pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=fmu_dir))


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


def test_the_native_fmus_are_the_native_kind(native_fmu_dir, fmu_dir, paper_raw):
    native, python = both(native_fmu_dir, fmu_dir, paper_raw)
    assert {f["kind"] for f in native.manifest["fmus"].values()} == {"native"}
    assert {f["kind"] for f in python.manifest["fmus"].values()} == {"pythonfmu"}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("law", ["sat", "sign", "implicit", "equivalent"])
@pytest.mark.parametrize("dead_time", [0.0, 0.37e-3, 2e-3])
def test_traces_equal_bit_for_bit(native_fmu_dir, fmu_dir, paper_raw, algorithm, law, dead_time):
    native, python = both(native_fmu_dir, fmu_dir, scenario(paper_raw, algorithm, law, dead_time))
    assert len(native.trace) > 1000
    assert bits(native.trace) == bits(python.trace)
    timeless = lambda metrics: {k: val for k, val in metrics.items() if k != "wall_time_s"}
    assert timeless(native.metrics) == timeless(python.metrics)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("case", ["options", "quantized", "law event", "wrong delay"])
def test_sampling_aware_options_and_quantization_equal(native_fmu_dir, fmu_dir, paper_raw, algorithm, case):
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
    native, python = both(native_fmu_dir, fmu_dir, raw)
    assert native.manifest["filled_parameters"] == python.manifest["filled_parameters"]
    assert bits(native.trace) == bits(python.trace)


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
def test_signal_source_fmu_traces_equal(native_fmu_dir, fmu_dir, paper_raw, source, algorithm):
    raw = scenario(paper_raw, algorithm, "sat", 0.0, stop=1.0)
    raw["signals"] = {}
    raw["fmus"]["source"] = {"fmu": "SignalSource", "parameters": SOURCES[source]}
    raw["connections"].append(["source.y", "controller.r"])
    if algorithm == "gauss-seidel":
        raw["master"]["order"] = ["source", "controller", "plant"]
    raw["output"]["variables"].append("source.y")
    native, python = both(native_fmu_dir, fmu_dir, raw)
    assert np.unique(native.trace["source.y"]).size > (1 if source != "constant" else 0)
    assert bits(native.trace) == bits(python.trace)


@pytest.mark.parametrize("kind", ["step", "pulse", "sine"])
def test_every_master_side_signal_kind(native_fmu_dir, fmu_dir, paper_raw, kind):
    raw = scenario(paper_raw, "gauss-seidel", "sat", 0.0, stop=1.0)
    raw["signals"]["controller.r"] = {"step": {"type": "step", "time": 0.3, "before": 0.0, "after": 1.0},
                                      "pulse": {"type": "pulse", "low": 0.0, "high": 1.0, "period": 0.5, "width": 0.2},
                                      "sine": {"type": "sine", "amplitude": 0.5, "frequency": 1.0}}[kind]
    native, python = both(native_fmu_dir, fmu_dir, raw)
    assert bits(native.trace) == bits(python.trace)


def failure(native_fmu_dir, fmu_dir, raw):
    errors = []
    for folder in (native_fmu_dir, fmu_dir):
        with pytest.raises(FMUError) as info:
            pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=folder)
        errors.append(info.value)
    return errors


def test_a_diverging_plant_fails_alike(native_fmu_dir, fmu_dir, paper_raw):
    raw = scenario(paper_raw, "gauss-seidel", "sign", 0.0)
    raw["fmus"]["plant"]["parameters"].update(gain=1e300)
    raw["metrics"] = None
    native, python = failure(native_fmu_dir, fmu_dir, raw)
    assert type(native) is type(python) is FMUDivergenceError
    assert (native.function, native.time, native.status) == (python.function, python.time, python.status)
    assert native.log[-1] == python.log[-1]


def test_a_bad_parameter_fails_alike(native_fmu_dir, fmu_dir, paper_raw):
    raw = scenario(paper_raw, "jacobi", "sat", 0.0)
    raw["events"] = [{"time": 0.5, "set": {"controller.delta": -1.0}}]
    native, python = failure(native_fmu_dir, fmu_dir, raw)
    assert (native.function, native.time, native.status) == (python.function, python.time, python.status)
    assert native.log[-1] == python.log[-1] == "ValueError: delta must be > 0, got -1.0"


RIG_CASES = {  # plant parameters of the rig's cases beside its baseline
    "baseline": {},
    "fractional dead time": {"dead_time": 0.37e-3},
    "whole-step dead time": {"dead_time": 2e-3},
    "12-bit D/A": {"dac_bits": 12},
    "sensor": {"v_from_y": True, "y_quantum": 0.01, "y_offset": 20.0},
    "quantized v": {"y_quantum": 0.01, "v_quantum": 0.5, "y_offset": -7.5, "dac_bits": 12, "dead_time": 0.37e-3},
}


def rig_scenario(paper_raw, algorithm, case, stop=0.3):
    """The rig under the sliding mode controller: a 50 mm pulse (up for 0.15 s), M0 = 30 kg, then 100 kg
    by an event at 0.15 s (a short run: the pythonfmu rig costs about 0.13 ms per RK4 substep)."""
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
def test_rig_traces_equal_bit_for_bit(native_fmu_dir, fmu_dir, paper_raw, algorithm, case):
    native, python = both(native_fmu_dir, fmu_dir, rig_scenario(paper_raw, algorithm, case))
    trace = native.trace
    assert len(trace) == 301 and trace["plant.y"].max() > 10.0 and np.unique(trace["plant.M"]).tolist() == [30.0, 100.0]
    assert np.unique(trace["plant.opening1"]).size > 100  # the valves move
    assert bits(native.trace) == bits(python.trace)
    timeless = lambda metrics: {k: val for k, val in metrics.items() if k != "wall_time_s"}
    assert timeless(native.metrics) == timeless(python.metrics)


def test_a_rig_without_bore_fails_alike(native_fmu_dir, fmu_dir, paper_raw):
    """bore = 0 has no rest pressure (A1 = 0): the rig starts with y = nan, which the controller refuses
    at its first input, in both kinds; alone, the rig's first step reports a diverged state."""
    raw = rig_scenario(paper_raw, "gauss-seidel", "baseline")
    raw["fmus"]["plant"]["parameters"]["bore"] = 0.0
    raw["metrics"] = None
    native, python = failure(native_fmu_dir, fmu_dir, raw)
    assert (native.function, native.time, native.status) == (python.function, python.time, python.status)
    assert str(native) == str(python) and "'y' = nan: only finite values are allowed" in str(native)
    raw["master"]["order"] = ["plant", "controller"]
    native, python = failure(native_fmu_dir, fmu_dir, raw)
    assert type(native) is type(python) is FMUDivergenceError
    assert (native.function, native.time, native.status) == (python.function, python.time, python.status)
    assert native.log[-1] == python.log[-1] == "ArithmeticError: rig state diverged in the step from t=0: x=nan, " \
                                               "v=nan, p1=nan, p2=nan"
