"""The master against the plain in-process loop, the time grid and events, on the real FMUs."""
import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.fmu_src import cylinder, smc

from loops import closed_loop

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
