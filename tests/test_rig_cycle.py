"""The rig theory's finite-amplitude cycle (analysis/theory/rig.py: harmonic balance of the sampled sliding
loop with LuGre's and the valves' describing functions) against independent computations: the describing
functions by quadrature and by hand, and a small measured case, the slow valve at h = 1 ms, where the
cycle, not the linear loop, sets δ_min."""
import math

import numpy as np
import pytest

import pneucosim
from pneucosim import api
from pneucosim.analysis.theory import rig as theory
from pneucosim.analysis.theory.loop import RIG, loop
from pneucosim.fmu_src import rig

SLOW = "scenarios/rig_step_slow.yaml"


@pytest.mark.parametrize("r", [0.5, 1.0, 1.5, 4.0, 20.0])
def test_the_saturations_describing_function_is_the_first_harmonic_by_quadrature(r):
    theta = (np.arange(20000) + 0.5) * 2.0 * math.pi / 20000
    first = 2.0 * np.mean(np.clip(r * np.sin(theta), -1.0, 1.0) * np.sin(theta)) / r
    assert theory.saturation_gain(r) == pytest.approx(first, rel=1e-6)


@pytest.mark.parametrize("ratio", [0.5, 1.0, 1.9, 2.1, 3.0])
def test_the_balanced_flows_gain_is_the_first_harmonic_at_zero_mean_flow_by_quadrature(ratio):
    """f(σ) = ratio·σ (σ > 0), σ (σ < 0) for σ = b + sin θ: b by bisection on the mean flow, the first harmonic
    by quadrature, relative to the mean slope."""
    theta = (np.arange(200000) + 0.5) * 2.0 * math.pi / 200000

    def flow(b):
        s = b + np.sin(theta)
        return np.where(s > 0.0, ratio * s, s)
    lo, hi = -1.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if flow(mid).mean() < 0.0 else (lo, mid)
    first = 2.0 * np.mean(flow(0.5 * (lo + hi)) * np.sin(theta))
    assert theory.balanced_flow_gain(ratio) == pytest.approx(first / (0.5 * (1.0 + ratio)), rel=1e-6)


def test_the_frictions_describing_function_is_coulombs_4_fc_over_pi_v_by_hand():
    """Far above v_s the steady LuGre force is F_c·sign(v) + σ2·v: its damping beyond σ2 is 4·F_c/(π·V)."""
    p = rig.BASELINE_RIG
    V = 100.0 * p.v_s
    assert theory.friction_damping(p, V, n=4000) == pytest.approx(4.0 * p.F_c / (math.pi * V), rel=2e-3)


def _chatters(delta):
    return pneucosim.run(SLOW, set={"controller.delta": delta, "master.step": 1e-3}).metrics["chattering"]


@pytest.mark.integration
def test_the_slow_valves_delta_min_is_the_cycles_not_the_linear_loops():
    """Slow valve, h = 1 ms, Gauss-Seidel: the sticking loop holds the piston far below the sliding loop's
    limit, so a run at 0.95 × the sliding limit (the linear loop unstable) does not chatter; the
    harmonic-balance cycle does: 0.9 × δ_cycle chatters, 1.1 × δ_cycle does not."""
    th = theory.theory_for(api.load(SLOW, {"master.step": 1e-3}))
    assert th["regime"] == "cycle" and th["delta_min"] == th["delta_min_cycle"]
    assert th["delta_min_sticking"] < 0.1 * th["delta_min_sliding"] and th["delta_min"] < 0.8 * th["delta_min_sliding"]
    assert not _chatters(0.95 * th["delta_min_sliding"])
    assert _chatters(0.9 * th["delta_min"])
    assert not _chatters(1.1 * th["delta_min"])


def test_the_cycle_exists_just_below_its_boundary_and_not_above():
    """Just below δ_cycle some amplitude keeps the balanced loop at |λ| ≥ 1, just above none does, and the
    cycle's frequency lies between the surface's slope c1 and the slow valve's 10 Hz."""
    s = api.load(SLOW, {"master.step": 1e-3})
    th = theory.theory_for(s)
    lp = loop(s, RIG)
    _, ym, piece, K = theory.worst_instant(lp, th["window"], 1e-3)
    p = piece.plant
    lin = theory.linearise(p, piece.controller, ym, "sliding", lp.x0[0], K)
    below, above = 0.98 * th["delta_min"], 1.02 * th["delta_min"]
    assert theory.cycle_exists(lin, p, 1e-3, 0.0, below) and not theory.cycle_exists(lin, p, 1e-3, 0.0, above)
    a0 = theory.band_amplitude(lin, p, 1e-3, 0.0, below)
    radius, omega = max(theory.cycle_radius(lin, p, 1e-3, 0.0, below, a0 * k) for k in theory.CYCLE_AMPLITUDES)
    assert radius >= 1.0 and piece.controller.c1 < omega < 2.0 * math.pi * p.f_v
