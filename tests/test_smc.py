"""The controller's plain functions: exact ZOH reference model against scipy, the law by hand."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pneucosim.fmu_src import smc

C = smc.PAPER_CONTROLLER


@pytest.mark.parametrize("am1,am2", [(64.0, 16.0), (64.0, 4.0), (64.0, 40.0), (1.0, 2.0), (2500.0, 10.0)])
@pytest.mark.parametrize("h", [1e-6, 1e-3, 0.05, 0.5])
def test_transition_matrix_equals_expm(am1, am2, h):
    A = np.array([[0.0, 1.0], [-am1, -am2]])
    assert np.allclose(np.array(smc.transition_matrix(am1, am2, h)), expm(A * h), rtol=1e-12, atol=1e-14)


@settings(max_examples=50, deadline=None)
@given(ym=st.floats(-5, 5), vm=st.floats(-20, 20), r=st.floats(-3, 3), h=st.floats(1e-5, 0.2))
def test_reference_step_is_the_exact_zoh_solution(ym, vm, r, h):
    phi = smc.transition_matrix(C.am1, C.am2, h)
    got = smc.reference_step(ym, vm, r, phi, C.am1, C.bm)
    ref = solve_ivp(lambda t, x: [x[1], -C.am1 * x[0] - C.am2 * x[1] + C.bm * r], (0, h), [ym, vm],
                    method="DOP853", rtol=1e-12, atol=1e-12)
    assert np.allclose(got, ref.y[:, -1], rtol=1e-9, atol=1e-9)


def test_reference_model_is_critically_damped_with_unit_dc_gain():
    """am2 = 2·sqrt(am1) and bm = am1: a step of r settles at r without overshoot."""
    assert C.am2 == 2 * math.sqrt(C.am1) and C.bm == C.am1
    ym = vm = 0.0
    phi = smc.transition_matrix(C.am1, C.am2, 1e-3)
    trace = []
    for _ in range(3000):
        ym, vm = smc.reference_step(ym, vm, 1.0, phi, C.am1, C.bm)
        trace.append(ym)
    assert max(trace) <= 1.0 + 1e-12 and trace[-1] == pytest.approx(1.0, abs=1e-9)


def test_law_by_hand():
    y, v, r, ym, vm = 0.3, 1.0, 0.5, 0.25, 0.8
    e, de = 0.05, 0.2
    S = 2.0 * e + de
    w = (64 * 0.25 + 16 * 0.8 + 64 * 0.5 + 0.005 * 500 + 2.0 * 0.2 + 0.1 * (4 * 1.0 + 0.5 * 0.3 + 1000))
    c = C._replace(delta=1.0)
    u, e_, S_, w_ = smc.control(y, v, r, ym, vm, c)
    assert (e_, S_) == pytest.approx((e, S), rel=1e-14) and w_ == pytest.approx(w, rel=1e-14)
    assert u == pytest.approx(-S / 1.0 * w / 0.005, rel=1e-13)
    c = C._replace(delta=0.1)
    assert smc.control(y, v, r, ym, vm, c)[0] == pytest.approx(-w / 0.005, rel=1e-13)  # saturated
    c = C._replace(law=smc.LAW_SIGN, delta=100.0)
    assert smc.control(y, v, r, ym, vm, c)[0] == pytest.approx(-w / 0.005, rel=1e-13)


def test_sign_and_sat():
    assert [smc.sat(x) for x in (-3, -0.5, 0, 0.5, 3)] == [-1, -0.5, 0, 0.5, 1]
    assert [smc.sign(x) for x in (-3, 0, 2)] == [-1, 0, 1]


def toy_loop(law, rho, D, n, psi=0.3, S0=5.0, lam=1.0, D_model=None, hb=1e-3, U=1e12):
    """S_(k+1) = S_k + ρ·h·b̂·ū_k + ψ with ū_k applied D = q + f steps late (written from the step index),
    closed by smc.model_law with loop_delay D_model (default D): the sampling-aware laws on a linear plant."""
    q, f = math.floor(D + 1e-9), D - math.floor(D + 1e-9)
    c = C._replace(law=smc.LAWS[law], estimator_gain=lam, loop_delay=D if D_model is None else D_model,
                   q1=1.0, M_nominal=1.0, gain_nominal=hb)  # h·b̂ = hb at h = 1, K = w = U
    sent = [0.0] * (int(smc.delay_split(c.loop_delay)[0]) + 2)
    us, S, S_prev, est, out = [], S0, None, 0.0, []
    for k in range(n):
        u, est = smc.model_law(S, U, 1.0, c, S_prev, est, sent)
        sent = sent[1:] + [u]
        us.append(u)
        old = us[k - q - 1] if k - q - 1 >= 0 else 0.0
        new = us[k - q] if k - q >= 0 else 0.0
        S_prev, S = S, S + rho * hb * (f * old + (1.0 - f) * new) + psi
        out.append(S)
    return out


def test_implicit_law_is_the_boundary_layer_of_width_h_b_K():
    hb, K = 2e-4, 3e4
    for S in (-10.0, -6.0, -1e-3, 0.0, 2.5, 5.9, 6.1, 40.0):
        expected = -K * smc.sat(S / (hb * K))
        assert smc.implicit_command(S, 0.0, hb, K) == pytest.approx(expected, rel=1e-13, abs=1e-12)


@pytest.mark.parametrize("D", [0.0, 1.0, 2.0, 0.5, 1.25])
def test_equivalent_law_removes_a_constant_disturbance_after_its_delay(D):
    """With b̂ = b and λ = 1 the predictor over D + 1 steps puts S on 0 a few steps after the estimate."""
    S = toy_loop("equivalent", 1.0, D, 40)
    assert abs(S[-1]) < 1e-9 and max(abs(x) for x in S[-10:]) < 1e-9


@pytest.mark.parametrize("D,rho,stable", [(0.0, 1.9, True), (0.0, 2.1, False), (1.0, 0.9, True), (1.0, 1.9, True)])
def test_implicit_law_with_its_predictor_is_stable_below_twice_the_nominal_gain(D, rho, stable):
    S = toy_loop("implicit", rho, D, 400, psi=0.0)
    assert (abs(S[-1]) < 1e-6) == stable


def test_implicit_law_without_the_predictor_at_one_step_is_stable_only_below_the_nominal_gain():
    assert abs(toy_loop("implicit", 0.9, 1.0, 600, psi=0.0, D_model=0.0)[-1]) < 1e-6
    assert abs(toy_loop("implicit", 1.1, 1.0, 600, psi=0.0, D_model=0.0)[-1]) > 1.0


def test_the_clipped_command_is_what_the_estimator_sees():
    """A bound U below the needed command: the commands stay within it and the estimate does not wind up."""
    S = toy_loop("equivalent", 1.0, 1.0, 300, psi=0.3, U=200.0, lam=0.2)  # ψ/hb = 300 > U: S ramps
    diffs = [b - a for a, b in zip(S[-20:], S[-19:])]
    assert all(d == pytest.approx(0.3 - 1e-3 * 200.0, rel=1e-9) for d in diffs)
