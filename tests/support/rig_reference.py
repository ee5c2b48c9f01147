"""The rig theory's computations one at a time, as analysis/theory/rig*.py did them before they were stacked
and compiled: a step's pieces from five matrix exponentials, one one-step map and one eigenproblem per
amplitude and round of the harmonic balance, the friction's describing function and the worst instant's
reference orbit in plain Python over fmu_src. tests/test_rig_speed.py compares the fast paths with these."""
import math

import numpy as np
from scipy.linalg import expm

from pneucosim.analysis.theory import rig as theory
from pneucosim.fmu_src import rig, smc


def pieces(A, B, h, f):
    """(Φ, Γ_early, Γ_late) of one step: Φ = exp(A·h), each Γ = ∫ exp(A·(h − s))·B ds over its part, the
    integral by a block exponential over the part carried to the step's end by its own exponential."""
    n = A.shape[0]

    def gamma(t0, t1):
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = A, B
        return expm(A * (h - t1)) @ expm(M * (t1 - t0))[:n, n]
    return expm(A * h), gamma(0.0, f * h), gamma(f * h, h)


def step_map(lin, h, delay_steps, delta):
    """The one-step map of the sampled loop (state, then the q + 1 stored commands), built entry by entry."""
    q = math.floor(delay_steps + 1e-9)
    f = delay_steps - q
    Phi, G_early, G_late = pieces(lin.A, lin.B, h, 0.0 if f < 1e-9 else f)
    n, m = theory.N_STATE, q + 1
    gain = -lin.K / delta * lin.C
    T = np.zeros((n + m, n + m))
    T[:n, :n] = Phi
    T[:n, n] = G_early
    if q == 0:
        T[:n, :n] += np.outer(G_late, gain)
    else:
        T[:n, n + 1] = G_late
    for i in range(m - 1):
        T[n + i, n + i + 1] = 1.0
    T[n + m - 1, :n] = gain
    return T


def critical_mode(T):
    """The oscillatory eigenpair of largest |λ| (λ = 1 and the real axis left out), or (0, None)."""
    lam, vec = np.linalg.eig(T)
    idx = [i for i in range(len(lam)) if abs(lam[i] - 1.0) > 1e-9 and abs(np.angle(lam[i])) > 1e-6]
    if not idx:
        return 0.0, None
    i = max(idx, key=lambda j: abs(lam[j]))
    return lam[i], vec[:theory.N_STATE, i]


def friction_damping(p, V, n=400):
    """2/V times the mean of (LuGre's steady force − σ2·v)·sin θ over n midpoints, v = V·sin θ, by rig.lugre."""
    forces = []
    for k in range(n):
        s = math.sin((k + 0.5) * 2.0 * math.pi / n)
        v = V * s
        z = math.copysign(rig.steady_friction(rig.stribeck(v, p), p), v) / p.sigma0
        forces.append((rig.lugre(v, z, p)[1] - p.sigma2 * v) * s)
    total = math.fsum(forces)
    return 2.0 * total / n / V


def describing(lin, p, x, delta):
    """The sliding loop with friction's and both valves' describing functions at the mode x."""
    d = rig.derived(p)
    u = -lin.K / delta * (lin.C @ x)
    errors = (abs(p.kappa / (2.0 * d.A1) * u - x[2]), abs(-p.kappa / (2.0 * d.A2) * u - x[3]))
    A, B = lin.A.copy(), lin.B.copy()
    A[1, 1] -= friction_damping(p, max(abs(x[1]), 1e-12)) / p.M0
    for row, col, err in ((6, 2, errors[0]), (8, 3, errors[1])):
        g = theory.saturation_gain(err / p.dp_band)
        A[row, col] *= g
        B[row] *= g
    return theory.Linear(A, B, lin.C, lin.bK, lin.K)


def cycle_radius(lin, p, h, delay_steps, delta, amplitude, iterations=12):
    """(|λ|, ω) of the harmonic balance at one amplitude: the fixed point on the mode, one loop at a time."""
    lam, x = critical_mode(step_map(lin, h, delay_steps, delta))
    for _ in range(iterations):
        if x is None:
            return 0.0, 0.0
        x = x * (amplitude / abs(lin.C @ x))
        new, x = critical_mode(step_map(describing(lin, p, x, delta), h, delay_steps, delta))
        done = abs(abs(new) - abs(lam)) < 1e-7
        lam = new
        if done:
            break
    return float(abs(lam)), float(abs(np.angle(lam)) / h)


def worst_instant(lp, window, grid):
    """(t, ym, piece, K) of the largest b·K over the window, the reference advanced one sample at a time."""
    ym, vm = lp.x0[2], lp.x0[3]
    best = (-1.0, None)
    for k in range(int(math.floor((lp.t1 - lp.t0) / grid + 1e-9)) + 1):
        t = lp.t0 + k * grid
        piece = next(pc for pc in lp.pieces if pc.start <= t < pc.end or pc is lp.pieces[-1])
        c, p = piece.controller, piece.plant
        r = lp.r(t)
        if t >= window[0] - 1e-12:
            K = smc.bound(ym, vm, r, ym, vm, 0.0, c) / c.q1
            if 1000.0 * p.kappa / p.M0 * K > best[0]:
                best = (1000.0 * p.kappa / p.M0 * K, (t, ym, piece, K))
        ym, vm = smc.reference_step(ym, vm, r, smc.transition_matrix(c.am1, c.am2, grid), c.am1, c.bm)
    return best[1]
