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
