"""The master against the plain in-process loop, the time grid and events, on the real FMUs."""
import copy

import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.fmu_src import cylinder, smc

from support.paths import PAPER_RAW
from support.loops import closed_loop

pytestmark = pytest.mark.integration


def _run(raw, tmp_path, *overrides):
    for item in overrides:
        raw = scenario.apply_override(raw, item)
    result = runner.run(scenario.parse(raw), tmp_path, plot=False)
    names, data = read_trace(tmp_path / "trace.csv")
    return result, {n: data[:, i] for i, n in enumerate(names)}


def _compare(trace, rows):
    t, y, u = map(np.array, zip(*rows))
    assert np.array_equal(trace["time"][1:], t) or np.allclose(trace["time"][1:], t, rtol=0, atol=1e-12)
    assert np.max(np.abs(trace["plant.y"][1:] - y)) <= 1e-9
    assert np.max(np.abs(trace["controller.u"][1:] - u)) <= 1e-9 * max(1.0, np.max(np.abs(u)))


CTL = smc.PAPER_CONTROLLER._replace(delta=25.0)


@pytest.mark.parametrize("algorithm,order,coupling", [
    ("gauss-seidel", ["controller", "plant"], "none"),
    ("jacobi", ["controller", "plant"], "delay"),
    ("jacobi", ["plant", "controller"], "delay"),
    ("gauss-seidel", ["plant", "controller"], "plant-first"),
])
def test_cosimulation_equals_in_process_loop(paper_raw, tmp_path, algorithm, order, coupling):
    paper_raw["master"].update(algorithm=algorithm, order=order)
    _, trace = _run(paper_raw, tmp_path)
    _compare(trace, closed_loop(1e-3, 2000, coupling, ctl=CTL))


def test_the_three_couplings_differ(paper_raw, tmp_path):
    """The contracts differ measurably, so the equalities above are not vacuous."""
    runs = [closed_loop(1e-3, 2000, c, ctl=CTL) for c in ("none", "delay", "plant-first")]
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert max(abs(p[1] - q[1]) for p, q in zip(runs[a], runs[b])) > 1e-6


def test_substeps_and_sign_law_match_the_loop(paper_raw, tmp_path):
    """h = 2.5e-4 (3 RK4 substeps of max_step 1e-4) with the discontinuous law of Theorem 3.1."""
    paper_raw["master"].update(step=2.5e-4, stop_time=0.5)
    paper_raw["metrics"]["transient"] = 0.1
    paper_raw["output"]["interval"] = 2.5e-4
    _, trace = _run(paper_raw, tmp_path, "controller.law=sign")
    _compare(trace, closed_loop(2.5e-4, 2000, "none", ctl=CTL._replace(law=smc.LAW_SIGN)))


@pytest.mark.parametrize("order", [["controller", "plant"], ["plant", "controller"]])
def test_grid_ends_at_stop_time_and_event_fires_at_k3000(paper_raw, tmp_path, order):
    paper_raw["master"].update(order=order, stop_time=15.0)
    paper_raw["output"]["interval"] = 0.5
    paper_raw["events"] = [{"time": 3.0, "set": {"plant.M0": 100.0}}]
    result, trace = _run(paper_raw, tmp_path)
    assert trace["time"][-1] == 15.0
    assert result.manifest["end_time"] == 15.0 and result.manifest["steps_done"] == 15000
    (event,) = result.events
    assert event["step"] == 3000 and event["requested_time"] == 3.0
    assert abs(event["applied_time"] - 3.0) < 1e-12


def test_event_changes_the_plant_from_that_step(paper_raw, tmp_path):
    paper_raw["master"]["stop_time"] = 1.0
    paper_raw["events"] = [{"time": 0.5, "set": {"plant.M0": 100.0, "controller.delta": 40.0}}]
    _, trace = _run(paper_raw, tmp_path)
    heavy = cylinder.PAPER_CYLINDER._replace(M0=100.0)
    rows = closed_loop(1e-3, 1000, "none", ctl=CTL, changes={500: (heavy, CTL._replace(delta=40.0))})
    _compare(trace, rows)


def test_non_multiple_stop_time_ends_with_a_shorter_step(paper_raw, tmp_path):
    paper_raw["master"].update(step=3e-3, stop_time=0.01)
    paper_raw["metrics"] = None
    paper_raw["output"]["interval"] = 3e-3
    result, trace = _run(paper_raw, tmp_path)
    assert list(trace["time"]) == pytest.approx([0, 0.003, 0.006, 0.009, 0.01], abs=1e-15)
    assert trace["time"][-1] == 0.01
    assert result.manifest["last_step"] == pytest.approx(0.001, abs=1e-15)


def _dead_time_run(paper_raw, tmp_path, algorithm, tau, h=2.5e-4, n=2000):
    paper_raw["master"].update(algorithm=algorithm, step=h, stop_time=n * h)
    paper_raw["metrics"]["transient"] = 0.1
    paper_raw["output"]["interval"] = h
    paper_raw["fmus"]["plant"]["parameters"] = {"dead_time": tau}
    return _run(paper_raw, tmp_path)[1]


@pytest.mark.parametrize("algorithm,coupling", [("gauss-seidel", "none"), ("jacobi", "delay")])
@pytest.mark.parametrize("tau_over_h", [0.3, 1.0, 2.5])
def test_dead_time_equals_the_in_process_loop(paper_raw, tmp_path, algorithm, coupling, tau_over_h):
    """h = 2.5e-4 in 3 RK4 substeps: τ = 0.3·h and 2.5·h switch inside a substep, τ = h on the step."""
    h = 2.5e-4
    trace = _dead_time_run(paper_raw, tmp_path, algorithm, tau_over_h * h)
    _compare(trace, closed_loop(h, 2000, coupling, ctl=CTL, dead_time=tau_over_h * h))


def test_dead_time_zero_is_bit_identical_to_no_dead_time(paper_raw, tmp_path):
    """dead_time = 0 takes today's path: the traces equal those of a plant without the parameter exactly."""
    zero = _dead_time_run(paper_raw, tmp_path / "zero", "gauss-seidel", 0.0)
    raw = copy.deepcopy(PAPER_RAW)
    raw["master"].update(step=2.5e-4, stop_time=0.5)
    raw["metrics"]["transient"] = 0.1
    raw["output"]["interval"] = 2.5e-4
    plain = _run(raw, tmp_path / "plain")[1]
    for name in ("plant.y", "plant.v", "controller.u", "controller.S"):
        assert np.array_equal(zero[name], plain[name])
    _compare(zero, closed_loop(2.5e-4, 2000, "none", ctl=CTL))


def test_gauss_seidel_with_one_step_dead_time_is_jacobi(paper_raw, tmp_path):
    gs = _dead_time_run(paper_raw, tmp_path / "gs", "gauss-seidel", 2.5e-4)
    jacobi = _dead_time_run(copy.deepcopy(PAPER_RAW), tmp_path / "jacobi", "jacobi", 0.0)
    for name in ("plant.y", "controller.u"):
        assert np.max(np.abs(gs[name] - jacobi[name])) <= 1e-9 * max(1.0, np.max(np.abs(jacobi[name])))
    assert np.max(np.abs(gs["plant.y"] - _dead_time_run(copy.deepcopy(PAPER_RAW), tmp_path / "gs0", "gauss-seidel",
                                                       0.0)["plant.y"])) > 1e-6  # the delay matters
