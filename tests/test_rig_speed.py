"""The rig theory's fast paths (analysis/theory/rig*.py: a step's pieces from one or two block
exponentials, the harmonic balance's amplitudes stacked, the worst instant's orbit and the friction's
describing function in cosim/vector.c) against the same quantities computed one at a time
(tests/support/rig_reference.py), on cells of docs/rig-study/theory.md where each limit binds and with a
fractional loop delay."""
import math

import numpy as np
import pytest

from pneucosim import api
from pneucosim.analysis.theory import rig as theory
from pneucosim.analysis.theory import theory as plain
from pneucosim.analysis.theory.loop import RIG, loop
from pneucosim.cosim import vector
from pneucosim.fmu_src import rig
from support import rig_reference as reference

CELLS = [("rig_step_slow", 1e-3, "jacobi", None),         # the cycle binds
         ("rig_step_baseline", 1e-2, "gauss-seidel", None),  # the cycle binds, the baseline valve
         ("rig_step_fast", 1e-4, "gauss-seidel", None),    # the sliding loop binds
         ("rig_step_baseline", 1e-3, "gauss-seidel", 1.5e-3)]  # a dead time of 1.5 steps: q = 1, f = 0.5


def _cell(name, h, algorithm, tau):
    s = api.load(f"scenarios/{name}.yaml")
    th = theory.theory_for(s, h, algorithm, tau)
    lp = loop(s, RIG)
    _, ym, piece, K = theory.worst_instant(lp, th["window"], min(h, 1e-3))
    lin = theory.linearise(piece.plant, piece.controller, ym, "sliding", lp.x0[0], K)
    D = plain.delay_of(th["coupling"], h, th["dead_time"])
    return s, th, lp, piece.plant, lin, D


@pytest.mark.parametrize("cell", CELLS, ids=lambda c: f"{c[0]}-{c[1]:g}-{c[2]}-{c[3]}")
def test_the_stacked_harmonic_balance_is_the_one_amplitude_at_a_time_balance(cell):
    """At 0.98 and 1.02 × the theory's δ_min, each amplitude's (|λ|, ω) of cycle_radii is the reference's
    (five exponentials a step, one eigenproblem a loop, the friction by math.fsum) to 1e-6, and so is
    whether a cycle exists."""
    _, th, _, p, lin, D = _cell(*cell)
    h = th["h"]
    for delta in (0.98 * th["delta_min"], 1.02 * th["delta_min"]):
        a0 = theory.band_amplitude(lin, p, h, D, delta)
        amplitudes = a0 * theory.CYCLE_AMPLITUDES
        fast = theory.cycle_radii(lin, p, h, D, delta, amplitudes)
        slow = np.array([reference.cycle_radius(lin, p, h, D, delta, a) for a in amplitudes])
        assert fast == pytest.approx(slow, rel=1e-6, abs=1e-12)
        assert theory.cycle_exists(lin, p, h, D, delta) == bool((slow[:, 0] >= 1.0).any())


@pytest.mark.parametrize("cell", CELLS, ids=lambda c: f"{c[0]}-{c[1]:g}-{c[2]}-{c[3]}")
def test_a_steps_pieces_and_map_are_the_five_exponentials_ones(cell):
    """Φ, Γ_early, Γ_late and the one-step map of the sliding loop, one loop and a stack of two (the second
    with a scaled input), against exp(A·h) and each part's integral carried by its own exponential."""
    _, th, _, p, lin, D = _cell(*cell)
    h, delta = th["h"], th["delta_min"]
    loop_ = theory.SampledLoop(lin, h, D)
    scale = max(np.abs(loop_.Phi).max(), 1.0)
    for fast, slow in zip((loop_.Phi, loop_.G_early, loop_.G_late), reference.pieces(lin.A, lin.B, h, loop_.f)):
        assert np.allclose(fast, slow, rtol=1e-9, atol=1e-12 * scale)
    T = reference.step_map(lin, h, D, delta)
    assert np.allclose(loop_.step_map(delta), T, rtol=1e-9, atol=1e-12 * np.abs(T).max())
    other = theory.Linear(lin.A, 0.5 * lin.B, lin.C, lin.bK, lin.K)
    stacked = theory.SampledLoop(theory.Linear(np.stack([lin.A, lin.A]), np.stack([lin.B, other.B]), lin.C, lin.bK,
                                               lin.K), h, D).step_map(delta)
    assert np.array_equal(stacked[0], loop_.step_map(delta))
    assert np.array_equal(stacked[1], theory.SampledLoop(other, h, D).step_map(delta))


@pytest.mark.parametrize("kernel", ["auto", "python"])
@pytest.mark.parametrize("cell", CELLS[:3], ids=lambda c: f"{c[0]}-{c[1]:g}-{c[2]}")
def test_the_worst_instant_and_the_frictions_damping_are_the_per_sample_loops(cell, kernel, monkeypatch):
    """The worst instant (compiled orbit or its Python loop) is the reference's sample by sample, to the bit;
    the friction's describing function at amplitudes from presliding to far above v_s is the quadrature's
    to 1e-12."""
    monkeypatch.setenv("PNEUCOSIM_KERNEL", kernel)
    if kernel == "python":
        assert not vector.available()[0]
    _, th, lp, p, _, _ = _cell(*cell)
    grid = min(th["h"], 1e-3)
    assert theory.worst_instant(lp, th["window"], grid) == reference.worst_instant(lp, th["window"], grid)
    V = p.v_s * np.geomspace(1e-3, 1e3, 7)
    assert theory.friction_dampings(p, V) == pytest.approx([reference.friction_damping(p, v) for v in V], rel=1e-12)


def test_the_theory_is_the_same_without_the_compiled_loops(monkeypatch):
    """theory_for on a cell where the cycle binds gives the same values to the bit with PNEUCOSIM_KERNEL=python."""
    s = api.load("scenarios/rig_step_slow.yaml")
    fast = theory.theory_for(s, 2e-3, "gauss-seidel")
    monkeypatch.setenv("PNEUCOSIM_KERNEL", "python")
    assert theory.theory_for(s, 2e-3, "gauss-seidel") == fast


def test_the_compiled_friction_refuses_a_record_of_other_fields():
    """The compiled steady friction is rig.lugre's at the bristles' steady state to the bit; a RigParams of
    another length than the C record's gives None (the Python loop then computes it), not a read past it."""
    if not vector.available()[0]:
        pytest.skip("the compiled array loops are not available")
    p = rig.BASELINE_RIG
    v = np.array([1e-3, -0.1])
    by_hand = [rig.lugre(x, math.copysign(rig.steady_friction(rig.stribeck(x, p), p), x) / p.sigma0, p)[1] - p.sigma2 * x
               for x in v]
    assert vector.steady_friction_block(p, v).tolist() == by_hand
    assert vector.steady_friction_block(tuple(p)[:-1], v) is None
