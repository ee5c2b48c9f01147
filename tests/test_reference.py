"""The continuous-time reference against independent solutions, and the co-simulation's order."""
import csv
import math

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from pneucosim.analysis.studies import convergence, reference
from pneucosim.config import scenario
from pneucosim.errors import ScenarioError
from pneucosim.fmu_src import cylinder, smc

from support.paths import SCENARIOS


def _scenario(raw, *overrides):
    for item in overrides:
        raw = scenario.apply_override(raw, item)
    return scenario.parse(raw)


LINEAR = ("plant.M1=0", "plant.friction_coulomb=0", "plant.friction_stribeck=0", "plant.disturbance_amplitude=0",
          "controller.p=1e9", "controller.ff=0", "controller.fp=0", "controller.fs=0", "controller.delta=2.5e7")


def test_linear_loop_matches_scipy_signal(paper_raw):
    """No friction, disturbance or mass variation, w ≈ q1·p: u = −(p/δ)·S, an LTI loop driven by r."""
    s = _scenario(paper_raw, *LINEAR, "master.stop_time=4")
    p, c = cylinder.PAPER_CYLINDER, smc.PAPER_CONTROLLER
    g = p.gain / p.M0 * 1e9 / 2.5e7  # b·K/δ with K = w/q1 = p
    A = np.array([[0, 1, 0, 0], [-g * c.c1, -g, g * c.c1, g], [0, 0, 0, 1], [0, 0, -c.am1, -c.am2]])
    B = np.array([[0], [0], [0], [c.bm]])
    t = np.linspace(0.0, 4.0, 4001)
    r = np.sin(0.5 * np.pi * t)
    _, _, x = signal.lsim((A, B, np.eye(4), np.zeros((4, 1))), r, t)
    ref = reference.solve(s, t)
    assert np.max(np.abs(ref.ym - x[:, 2])) < 1e-6
    assert np.max(np.abs(ref.y - x[:, 0])) < 1e-4 * np.max(np.abs(x[:, 0]))  # w = q1·p·(1 + O(3e-5))
    assert np.allclose(ref.e, ref.y - ref.ym) and np.allclose(ref.S, c.c1 * ref.e + ref.v - ref.vm)


def test_two_explicit_methods_agree_on_the_paper_case(paper_raw):
    s = _scenario(paper_raw)
    t = np.linspace(0.0, 2.0, 201)
    a, b = reference.solve(s, t), reference.solve(s, t, method="RK45")
    assert np.max(np.abs(a.y - b.y)) < 1e-8 and np.max(np.abs(a.u - b.u)) < 1e-4


def test_events_change_parameters_at_their_exact_time(paper_raw):
    paper_raw["events"] = [{"time": 1.0, "set": {"plant.M0": 60.0, "controller.delta": 10.0}}]
    s = _scenario(paper_raw)
    t = np.linspace(0.0, 2.0, 201)
    ref = reference.solve(s, t)
    lp = reference.loop(s)
    assert [(a, b) for a, b, _, _ in lp.pieces] == [(0.0, 1.0), (1.0, 2.0)]
    p, c = cylinder.PAPER_CYLINDER, smc.PAPER_CONTROLLER._replace(delta=25.0)
    opts = dict(method="DOP853", rtol=1e-10, atol=1e-12, dense_output=True)
    first = solve_ivp(reference.rhs, (0, 1), [0, 0, 0, 0], args=(p, c, lp.r), **opts)
    second = solve_ivp(reference.rhs, (1, 2), first.y[:, -1], args=(p._replace(M0=60.0), c._replace(delta=10.0), lp.r), **opts)
    expected = np.concatenate([first.sol(t[t < 1])[0], second.sol(t[t >= 1])[0]])
    assert np.max(np.abs(ref.y - expected)) < 1e-9


def test_trace_has_the_cosimulation_columns(paper_raw, tmp_path):
    s = _scenario(paper_raw, "master.stop_time=0.5", "metrics.transient=0.1")
    result = reference.reference_trace(s, tmp_path / "ref.csv", interval=0.01)
    with open(tmp_path / "ref.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time", "plant.y", "plant.v", "controller.ym", "controller.e", "controller.u", "controller.S"]
    assert len(rows) == 52 and float(rows[-1][0]) == 0.5
    assert float(rows[30][1]) == result.y[29] and float(rows[30][6]) == result.S[29]


def test_unsupported_cases_are_refused(paper_raw):
    with pytest.raises(ScenarioError, match="sign law"):
        reference.solve(_scenario(paper_raw, "controller.law=sign"), [0.0, 1.0])
    raw = dict(paper_raw, connections=paper_raw["connections"][:2])
    with pytest.raises(ScenarioError, match="standard loop"):
        reference.loop(scenario.parse(raw))


def test_an_implicit_method_stalling_at_the_friction_jump_is_reported_not_hung(paper_raw):
    """δ = 1000, reversal at t ≈ 1.41: LSODA (in BDF mode) creeps towards v = 0; DOP853 crosses."""
    s = _scenario(paper_raw, "controller.delta=1000", "master.stop_time=4")
    t = np.linspace(0, 4, 11)
    with pytest.raises(reference.Stalled, match="friction jump"):
        reference.solve(s, t, method="LSODA", max_calls=20000)
    ref = reference.solve(s, t)
    assert ref.v[3] > 0 > ref.v[4]  # it does reverse


@pytest.mark.integration
def test_zoh_coupling_is_first_order(paper_raw, fmu_dir, tmp_path):
    """δ = 200: g·h <= 0.14 on these steps; max |y_cosim − y_ref| must fall like h."""
    s = _scenario(paper_raw, "controller.delta=200", "master.stop_time=4")
    result = convergence.convergence(s, [2e-3, 1e-3, 5e-4, 2.5e-4], png=tmp_path / "order.png", fmu_dir=fmu_dir)
    assert result.order == pytest.approx(1.0, abs=0.15)
    assert all(b < a for a, b in zip(result.errors[::-1], result.errors[-2::-1]))
    assert (tmp_path / "order.png").stat().st_size > 1000
    assert math.isclose(convergence.fit_order([1e-3, 1e-2], [2e-4, 2e-3]), 1.0)


@pytest.mark.integration
def test_reference_refuses_a_dead_time_with_one_line(tmp_path, capsys):
    from pneucosim.cli import main
    code = main(["reference", str(SCENARIOS / "quickstart.yaml"), "--set", "plant.dead_time=1e-4", "--out", str(tmp_path / "r")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plant.dead_time = 0.0001" in err[0] and "allowed is 0" in err[0]
