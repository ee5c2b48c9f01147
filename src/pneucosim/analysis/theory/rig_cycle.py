"""The rig's finite-amplitude cycle by harmonic balance (rig.py's nonlinear part), over the sliding loop
of rig_loop.

Where the *sticking* loop is stable the bristles can hold the piston at rest, and a cycle can still
live at a finite amplitude, which the step's transient reaches: harmonic balance (cycle_radii)
replaces the two nonlinearities that a sliding cycle meets by their describing functions at the
critical mode's amplitude, LuGre's Coulomb and Stribeck force (an equivalent damping, ≈ 4·F_c/(π·V))
and each valve's clipped pressure error (saturation_gain), and a cycle exists at δ where some
amplitude keeps the quasi-linear sampled loop at |λ| ≥ 1 (cycle_exists). No constant is fitted: the
amplitudes scanned are multiples of the one at which the valves' bands saturate (band_amplitude).
No FMU, no fmpy, no scipy.integrate: the physics is fmu_src's.
"""
from __future__ import annotations

import math

import numpy as np

from ...cosim import vector
from ...errors import NoBoundaryError
from ...fmu_src import rig
from .rig_loop import N_STATE, Linear, SampledLoop


def saturation_gain(r: float) -> float:
    """The describing function of clip(x, −1, 1) for x = r·sin θ: 1 for r ≤ 1, else
    (2/π)·(asin(1/r) + √(1 − 1/r²)/r)."""
    r = abs(r)
    if r <= 1.0:
        return 1.0
    q = 1.0 / r
    return 2.0 / math.pi * (math.asin(q) + q * math.sqrt(1.0 - q * q))


def friction_dampings(p: rig.RigParams, V, n: int = 400) -> np.ndarray:
    """The describing function [N·s/m] of LuGre's steady force less its viscous σ2·v for v = V·sin θ (the
    bristles at their steady state, rig.lugre), for each amplitude of V: 4·F_c/(π·V) for V ≫ v_s, more
    with Stribeck's rise. The forces by cosim/vector.c's loop over fmu_src/c's LuGre, else by rig.lugre in
    Python (the same values), at n points of θ."""
    theta = (np.arange(n) + 0.5) * 2.0 * math.pi / n
    V = np.asarray(V, dtype=float)
    velocity = V[:, None] * np.sin(theta)
    force = vector.steady_friction_block(p, velocity.ravel())
    if force is None:
        force = np.array([rig.lugre(v, math.copysign(rig.steady_friction(rig.stribeck(v, p), p), v) / p.sigma0, p)[1]
                          - p.sigma2 * v for v in velocity.ravel()])
    return 2.0 * np.mean(force.reshape(velocity.shape) * np.sin(theta), axis=1) / V


def friction_damping(p: rig.RigParams, V: float, n: int = 400) -> float:
    """friction_dampings at one amplitude V [m/s]."""
    return float(friction_dampings(p, [V], n)[0])


def _critical_modes(T: np.ndarray) -> list:
    """The oscillatory eigenpair (λ, x) of largest |λ| of each one-step map of a stack (the limit cycle's
    candidate; (0, None) where there is none), from one stacked eigenproblem."""
    if not np.isfinite(T).all():
        raise NoBoundaryError("the rig's harmonic balance met a one-step map that is not finite: no cycle "
                              "boundary can be computed for these parameters")
    found = []
    for lam, vec in zip(*np.linalg.eig(T)):
        idx = np.where((np.abs(lam - 1.0) > 1e-9) & (np.abs(np.angle(lam)) > 1e-6))[0]
        i = idx[np.argmax(np.abs(lam[idx]))] if idx.size else None
        found.append((0.0, None) if i is None else (lam[i], vec[:N_STATE, i]))
    return found


def _critical_mode(T: np.ndarray):
    """_critical_modes of one one-step map."""
    return _critical_modes(T[None])[0]


def _describing(lin: Linear, p: rig.RigParams, modes, delta: float) -> Linear:
    """The sliding loop with the describing functions at each mode x of modes (scaled to its amplitude), as
    a stack of loops: friction's damping at the velocity amplitude |x[1]|, each valve's band at its pressure
    error's amplitude."""
    d = rig.derived(p)
    A, B = np.repeat(lin.A[None], len(modes), axis=0), np.repeat(lin.B[None], len(modes), axis=0)
    damping = friction_dampings(p, [max(abs(x[1]), 1e-12) for x in modes])
    for j, x in enumerate(modes):
        u = -lin.K / delta * (lin.C @ x)
        errors = (abs(p.kappa / (2.0 * d.A1) * u - x[2]), abs(-p.kappa / (2.0 * d.A2) * u - x[3]))
        A[j, 1, 1] -= damping[j] / p.M0
        for row, col, err in ((6, 2, errors[0]), (8, 3, errors[1])):  # σ̈_i's input ω²·clip((p_ci − p_i)/Δp)
            g = saturation_gain(err / p.dp_band)
            A[j, row, col] *= g
            B[j, row] *= g
    return Linear(A, B, lin.C, lin.bK, lin.K)


def cycle_radii(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float, amplitudes,
                iterations: int = 12) -> np.ndarray:
    """Rows (|λ|, ω [rad/s]) of the critical mode of the sampled sliding loop (lin) made quasi-linear at a
    cycle of |S| = amplitude [mm/s], one per amplitude (harmonic balance, the module docstring): a fixed
    point on the mode's shape from the linear loop's, until |λ| settles to 1e-7 or `iterations` rounds.
    The amplitudes' fixed points run side by side, each stopping on its own, their loops' matrix
    exponentials and eigenproblems stacked in each round. |λ| ≥ 1: a cycle of that amplitude keeps or grows."""
    lam0, x0 = _critical_mode(SampledLoop(lin, h, delay_steps).step_map(delta))
    lam, x = [lam0] * len(amplitudes), [x0] * len(amplitudes)
    active = list(range(len(amplitudes))) if x0 is not None else []
    for _ in range(iterations):
        if not active:
            break
        quasi = _describing(lin, p, [x[i] * (amplitudes[i] / abs(lin.C @ x[i])) for i in active], delta)
        found = _critical_modes(SampledLoop(quasi, h, delay_steps).step_map(delta))
        settled = [abs(abs(new) - abs(lam[i])) < 1e-7 or mode is None for i, (new, mode) in zip(active, found)]
        for i, (new, mode) in zip(active, found):
            lam[i], x[i] = new, mode
        active = [i for i, done in zip(active, settled) if not done]
    return np.array([(abs(value), abs(np.angle(value)) / h) for value in lam], dtype=float).reshape(-1, 2)


def cycle_radius(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float, amplitude: float,
                 iterations: int = 12) -> tuple[float, float]:
    """cycle_radii at one amplitude: (|λ|, ω [rad/s])."""
    radius, omega = cycle_radii(lin, p, h, delay_steps, delta, [amplitude], iterations)[0]
    return float(radius), float(omega)


def band_amplitude(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float) -> float:
    """The |S| [mm/s] at which the linear loop's critical mode drives a valve's pressure error to its band."""
    _, x = _critical_mode(SampledLoop(lin, h, delay_steps).step_map(delta))
    if x is None:
        return math.nan
    x = x / abs(lin.C @ x)
    d = rig.derived(p)
    u = -lin.K / delta * (lin.C @ x)
    err = max(abs(p.kappa / (2.0 * d.A1) * u - x[2]), abs(-p.kappa / (2.0 * d.A2) * u - x[3]))
    return p.dp_band / err


CYCLE_AMPLITUDES = np.geomspace(0.3, 30.0, 13)  # × band_amplitude: from linear to deep in saturation


def cycle_exists(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float) -> bool:
    """Whether some cycle amplitude (CYCLE_AMPLITUDES × band_amplitude) keeps the quasi-linear loop at |λ| ≥ 1."""
    a0 = band_amplitude(lin, p, h, delay_steps, delta)
    if not math.isfinite(a0):
        return False
    return bool(np.any(cycle_radii(lin, p, h, delay_steps, delta, a0 * CYCLE_AMPLITUDES)[:, 0] >= 1.0))


def delta_min_cycle(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, lo: float, hi: float,
                    rel_tol: float = 5e-3) -> float:
    """The largest δ in [lo, hi] at which a finite-amplitude cycle exists (cycle_exists), by bisection on
    log δ; lo when none exists at lo, hi when one exists at hi."""
    if not cycle_exists(lin, p, h, delay_steps, lo):
        return lo
    if cycle_exists(lin, p, h, delay_steps, hi):
        return hi
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if cycle_exists(lin, p, h, delay_steps, mid) else (lo, mid)
    return hi
