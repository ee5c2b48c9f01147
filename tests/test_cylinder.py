"""The plant's plain functions against hand calculations and scipy."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneucosim.fmu_src import cylinder as c

P = c.PAPER_CYLINDER


def test_mass_friction_disturbance_by_hand():
    y, v, t = 0.7, 3.0, 1.2
    M = 30 + 70 * abs(math.sin(0.7))
    assert c.mass(y, P) == pytest.approx(M, rel=1e-15)
    assert c.friction(M, v, P) == pytest.approx(3.25 * M - 250 * math.exp(-3.0 / 20), rel=1e-15)
    assert c.friction(M, -v, P) == pytest.approx(-(3.25 * M - 250 * math.exp(-3.0 / 20)), rel=1e-15)
    assert c.disturbance(t, y, P) == pytest.approx(100 * math.sin(1.2) * math.sin(0.7) / 1.7, rel=1e-15)


def test_sign_of_zero_is_zero_so_a_resting_piston_feels_no_friction():
    assert c.sign(0.0) == 0.0 and c.sign(-0.0) == 0.0 and c.sign(2.0) == 1.0 and c.sign(-1e-300) == -1.0
    assert c.friction(50.0, 0.0, P) == 0.0


def test_physical_stribeck_sign_is_a_parameter():
    physical = P._replace(friction_stribeck=250.0)
    assert c.friction(30.0, 1e-9, physical) > c.friction(30.0, 1e-9, P)


@pytest.mark.parametrize("h,max_step,n", [(1e-3, 1e-4, 10), (1e-4, 1e-4, 1), (1e-5, 1e-4, 1),
                                          (2.5e-4, 1e-4, 3), (0.3, 0.1, 3)])
def test_substeps(h, max_step, n):
    assert c.substeps(h, max_step) == n


def test_rk4_advance_matches_scipy_for_held_u():
    """Away from v = 0 the right-hand side is smooth and RK4 with 1e-4 substeps is ~1e-12 accurate."""
    t0, y0, v0, u, h = 0.3, 0.4, 5.0, 3.0, 0.01
    y, v = c.advance(t0, y0, v0, u, h, 1e-4, P)
    ref = solve_ivp(lambda t, x: [x[1], c.acceleration(t, x[0], x[1], u, P)], (t0, t0 + h), [y0, v0],
                    method="DOP853", rtol=1e-13, atol=1e-14)
    assert np.allclose([y, v], ref.y[:, -1], rtol=0, atol=1e-10)


def test_rk4_is_fourth_order():
    def err(dt):
        y, v = c.advance(0.0, 0.4, 5.0, 3.0, 0.1, dt, P)
        ref = c.advance(0.0, 0.4, 5.0, 3.0, 0.1, 1e-5, P)
        return abs(y - ref[0]) + abs(v - ref[1])
    order = math.log2(err(0.02) / err(0.01))
    assert 3.7 < order < 4.3


def _delayed(history, tau, t=0.3, y=0.4, v=5.0, h=2.5e-4, max_step=1e-4):
    from collections import deque
    return c.advance_delayed(t, y, v, deque(history), tau, h, max_step, P)


def test_dead_time_zero_is_bit_identical_to_advance():
    assert _delayed([(0.3, 3.0)], 0.0) == c.advance(0.3, 0.4, 5.0, 3.0, 2.5e-4, 1e-4, P)


def test_dead_time_splits_the_substep_at_the_switch_by_hand():
    """h = 2.5e-4 in 3 substeps; the input of step t = 0.3 - h switches to that of t = 0.3 at 0.3 + τ."""
    h, tau = 2.5e-4, 0.1e-4  # switch 1e-5 into the first substep (dt = 8.33e-5)
    y, v = _delayed([(0.3 - h, -2.0), (0.3, 3.0)], tau)
    dt = h / 3
    ref = c.rk4_step(0.3, 0.4, 5.0, -2.0, tau, P)
    ref = c.rk4_step(0.3 + tau, *ref, 3.0, dt - tau, P)
    for i in (1, 2):
        ref = c.rk4_step(0.3 + i * dt, *ref, 3.0, dt, P)
    assert (y, v) == pytest.approx(ref, rel=0, abs=1e-13)


def test_dead_time_before_the_first_input_applies_zero():
    y, v = _delayed([(0.3, 3.0)], 1.0)
    assert (y, v) == c.advance(0.3, 0.4, 5.0, 0.0, 2.5e-4, 1e-4, P)


def test_applied_input_and_pruning():
    from collections import deque
    history = deque([(0.0, 1.0), (0.1, 2.0), (0.2, 3.0), (0.3, 4.0)])
    assert [c.applied_input(history, s) for s in (-0.05, 0.05, 0.15, 0.35)] == [0.0, 1.0, 2.0, 4.0]
    c.prune_history(history, 0.3, 0.15)  # from t − τ = 0.15 on, the input of 0.1 is the oldest needed
    assert list(history) == [(0.1, 2.0), (0.2, 3.0), (0.3, 4.0)]
