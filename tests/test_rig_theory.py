"""The rig's linear loop theory (analysis/theory/rig.py) against independent results: the continuous-time
limit (eigenvalues of A − (K/δ)·B·C, no discretisation) and the idealised plant's sampled limit
(g·h)_crit = 2 without delay, 1 with one step, which valves far faster than the step must give."""
import numpy as np
import pytest

from pneucosim.analysis.theory import rig as theory
from pneucosim.fmu_src import rig, smc

C = smc.PAPER_CONTROLLER


def continuous_lag(lin):
    """T_a from the continuous loop: the least δ with every eigenvalue of A − (K/δ)·B·C in the left half plane
    (the conserved mode at λ = 0 left out), by bisection."""
    def stable(delta):
        lam = np.linalg.eigvals(lin.A - lin.K / delta * np.outer(lin.B, lin.C))
        return np.max(lam.real[np.abs(lam) > 1e-7]) < 0.0
    lo, hi = lin.bK * 1e-6, lin.bK * 1.0
    assert stable(hi) and not stable(lo)
    while hi / lo > 1.0001:
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
    return hi / lin.bK


@pytest.mark.parametrize("valve", ["fast", "baseline", "slow"])
def test_equivalent_lag_is_the_continuous_loops_limit(valve):
    lin = theory.linearise(rig.BASELINE_RIG._replace(**rig.VALVE_CLASSES[valve]), C, 50.0, "sliding")
    assert theory.equivalent_lag(lin, 1e-7) == pytest.approx(continuous_lag(lin), rel=3e-3)


def test_a_valve_far_faster_than_the_step_gives_the_idealised_sampled_limit():
    """f_v = 50 kHz and no friction: at h = 10 ms (T_a/h < 1e-3) the layer loop is the idealised plant's,
    δ_min = b·K·h/2 (Gauss-Seidel) and b·K·h (Jacobi, one step of delay). (A lag of a fraction of a step
    lowers the Gauss-Seidel limit first, as a dead time does: 0.43·b·K·h at T_a = 0.06·h.)"""
    p = rig.BASELINE_RIG._replace(f_v=50000.0, C_valve=1e-8 * 50000 / 30, dp_band=15000.0, F_s=1e-9, F_c=1e-9,
                                  sigma0=0.0, sigma1=0.0, sigma2=0.0)
    lin = theory.linearise(p, C, 50.0, "sliding")
    h = 1e-2
    assert theory.delta_min(lin, h, 0.0) == pytest.approx(lin.bK * h / 2.0, rel=0.02)
    assert theory.delta_min(lin, h, 1.0) == pytest.approx(lin.bK * h / 1.0, rel=0.02)


def test_the_gain_is_the_paper_laws_at_the_hold():
    """b·K = 13.59/M · w/q1, w from eq. 18 at y = ym = r = 50 mm at rest: 3200 + 3200 + q1·p + q2·(fp·50 + fs)."""
    lin = theory.linearise(rig.BASELINE_RIG, C, 50.0)
    w = 64 * 50 + 64 * 50 + 0.005 * 500 + 0.1 * (0.5 * 50 + 1000)
    assert lin.bK == pytest.approx(13.59 / 30.0 * w / 0.005, rel=1e-12)


def test_delay_and_slower_sampling_never_lower_delta_min_of_the_sliding_loop():
    lin = theory.linearise(rig.BASELINE_RIG, C, 50.0, "sliding")
    gs = [theory.delta_min(lin, h, 0.0) for h in (1e-4, 1e-3, 1e-2)]
    jac = [theory.delta_min(lin, h, 1.0) for h in (1e-4, 1e-3, 1e-2)]
    assert gs == sorted(gs) and jac == sorted(jac) and all(j >= g for g, j in zip(gs, jac))


def test_unknown_regime_is_refused():
    with pytest.raises(ValueError, match="regime must be one of sticking, sliding"):
        theory.linearise(rig.BASELINE_RIG, C, 50.0, "rolling")
