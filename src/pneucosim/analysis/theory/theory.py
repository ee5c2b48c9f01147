"""Sampled-data limit of the boundary-layer law (Remark 3.3): how small δ may be for a sampling step h.

Inside the layer the law u = −(w/q1)·S/δ is a linear gain: the plant's acceleration gets −g·S with
g = b·K/δ, b = gain/M(y), K = w/q1. Over one step u is held, so the error obeys (docs/theory.md)

    e_{k+1} = e_k + h·ė_k + h²/2·a_k,   ė_{k+1} = ė_k + h·a_k,   a_k = −g·S_j
    j = k (no delay: Gauss-Seidel, either order)  or  j = k − 1 (one step of delay: Jacobi)

and with G = g·h, γ = c1·h the characteristic polynomials are

    none:   (z − 1)²   + G·[(z − 1)(1 + γ/2) + γ] = 0      stable iff G < 2         (flip, z = −1)
    delay:  z·(z − 1)² + G·[(z − 1)(1 + γ/2) + γ] = 0      stable iff G < (1 − 3γ/2)/(1 − γ/2)²
                                                            (complex pair at ≈ ±60°, period ≈ 6 steps)

The frozen-coefficient limit is δ_min = max_k b_k·K_k·h / G_crit over the window, with b and K taken
along the reference-model trajectory assuming perfect tracking (y = ym, ẏ = ẏm, ė = 0): no closed-loop
simulation is needed, the reference model is advanced exactly with smc.reference_step as the FMU does.
The frozen limit holds at one instant, the M minimum; a run only passes it, so the sampled mode must
grow from its seed during a short unstable window and the observed boundary sits below the limit by
O(√h). surface_model keeps that time variation (the same recursion along the trajectory, forced by the
drift of the equivalent control, with the saturation) and delta_min_model finds its boundary under
the metrics' chattering rule. This module is master-side (numpy); the physics comes from
fmu_src.cylinder and fmu_src.smc.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ...cosim.metrics import burst_steps, chattering
from ...errors import NoBoundaryError
from ...fmu_src import cylinder, smc
from . import deadtime
from .deadtime import jury_stable  # noqa: F401 - part of this module's interface
from .failures import short_window
from .loop import loop
from .numerics import bisect_boundary

COUPLINGS = ("none", "delay")
GROWTH_CHUNK = 4096  # samples per call of spectral_radius in growth_exponent
SAMPLES_CHUNK = 1 << 16  # rows of t and r at a time in samples' C path
THEORY_FIELDS = ("t", "ym", "bK", "c1", "sigma")  # what theory_for reads of the samples
ALGORITHM_COUPLING = {"gauss-seidel": "none", "jacobi": "delay", "plant-first": "none"}


def coupling_of(name: str) -> str:
    """'none' or 'delay' from a coupling or master algorithm name.

    Gauss-Seidel has no delay in the feedback in either order: with the plant first, the controller's
    doStep(t_k) already samples y(t_k+1), so u on [t_k+1, t_k+2) is computed from y(t_k+1); only r
    and the reference model are one step late (tests/support/loops.py "plant-first"), which shifts the
    forcing, not the loop gain. Jacobi holds the sample of t_(k−1) over [t_k, t_k+1): one step of delay.
    """
    if name in COUPLINGS:
        return name
    if name not in ALGORITHM_COUPLING:
        raise ValueError(f"coupling: expected one of {COUPLINGS + tuple(ALGORITHM_COUPLING)}, got {name!r}")
    return ALGORITHM_COUPLING[name]


def characteristic(G: float, gamma: float, coupling: str) -> np.ndarray:
    """Coefficients (highest power first) of the characteristic polynomial of the sampled layer loop."""
    loop = G * np.array([1.0 + gamma / 2.0, -1.0 + gamma / 2.0])  # G·[(z − 1)(1 + γ/2) + γ]
    if coupling_of(coupling) == "none":
        return np.array([1.0, -2.0 + loop[0], 1.0 + loop[1]])
    return np.array([1.0, -2.0, 1.0 + loop[0], loop[1]])


def spectral_radius(G, gamma: float, coupling: str) -> np.ndarray:
    """Largest |root| of the characteristic polynomial, vectorised over G (companion eigenvalues)."""
    G = np.atleast_1d(np.asarray(G, dtype=float))
    coeffs = np.stack([np.broadcast_to(c, G.shape) for c in _coefficients(G, gamma, coupling)], axis=-1)
    n = coeffs.shape[-1] - 1
    companion = np.zeros(G.shape + (n, n))
    companion[..., 0, :] = -coeffs[..., 1:]
    companion[..., np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.abs(np.linalg.eigvals(companion)).max(axis=-1)


def _coefficients(G, gamma, coupling):
    c = [1.0, -2.0 + G * (1.0 + gamma / 2.0), 1.0 + G * (-1.0 + gamma / 2.0)]
    if coupling_of(coupling) == "none":
        return c
    return [1.0, -2.0, 1.0 + G * (1.0 + gamma / 2.0), G * (-1.0 + gamma / 2.0)]


def critical_gain(gamma: float, coupling: str) -> float:
    """(g·h)_crit, exact: 2 without delay; (1 − 3γ/2)/(1 − γ/2)² with one step of delay (γ = c1·h)."""
    if coupling_of(coupling) == "none":
        return 2.0
    return (1.0 - 1.5 * gamma) / (1.0 - 0.5 * gamma) ** 2


@dataclass(frozen=True)
class Samples:
    """The perfect-tracking trajectory at the communication points t_k, with the loop gain b·K."""

    t: np.ndarray
    ym: np.ndarray
    vm: np.ndarray
    r: np.ndarray
    bK: np.ndarray       # b·K = gain/M(ym) · w(ym, vm, r, ė = 0)/q1
    c1: np.ndarray
    sigma: np.ndarray    # S/δ held by the equivalent control: −q1·u_eq/w (see equivalent_surface)
    w: np.ndarray        # the bound w(ym, vm, r, ė = 0) of eq. 18
    q2ff: np.ndarray     # q2·ff, the bound's weight on |ẏ|


def samples(pieces, r, start: float, stop: float, h: float, ym0=0.0, vm0=0.0, r_block=None, keep=None) -> Samples:
    """Reference model advanced exactly over each step with r held, as the controller FMU does.

    pieces: ((t_from, CylinderParams, ControllerParams), ...) ascending; a piece applies from the first
    communication point at or after t_from (as the master applies events). r_block: r over an array of
    times (Signal.block_function; the same values as r): with it the table is computed in C
    (cosim/vector.c, the same values to the bit; tests/test_theory.py), else in this Python loop.
    keep: the fields to compute with r_block (the others None; c1 a read-only broadcast of its one value when
    every piece has the same), default all.
    """
    n = max(1, int(np.ceil((stop - start) / h - 1e-6)))
    fast = _samples_c(pieces, r_block, start, stop, h, n, ym0, vm0, keep) if r_block is not None else None
    if fast is not None:
        return Samples(*fast)
    out = np.empty((n + 1, 9))
    ym, vm, j, phi_key, phi = ym0, vm0, 0, None, None
    for k in range(n + 1):
        t = min(start + k * h, stop)
        while j + 1 < len(pieces) and pieces[j + 1][0] <= t + 1e-6 * h:
            j += 1
        p, c = pieces[j][1], pieces[j][2]
        rk = r(t)
        w = smc.bound(ym, vm, rk, ym, vm, 0.0, c)
        out[k] = (t, ym, vm, rk, p.gain / cylinder.mass(ym, p) * w / c.q1, c.c1,
                  equivalent_surface(t, ym, vm, rk, w, p, c), w, c.q2 * c.ff)
        if (c.am1, c.am2) != phi_key:
            phi_key, phi = (c.am1, c.am2), smc.transition_matrix(c.am1, c.am2, h)
        ym, vm = smc.reference_step(ym, vm, rk, phi, c.am1, c.bm)
    return Samples(*out.T)


def _samples_c(pieces, r_block, start, stop, h, n, ym0, vm0, keep):
    """samples' table computed by cosim/vector.c (fmu_src/c's formulas, the same operations) as one
    contiguous row per kept field (None for the others), in chunks of SAMPLES_CHUNK rows (t and r of a
    chunk at a time); None when it is not built or a value would raise (the Python loop then raises it)."""
    from ...cosim import vector
    if not vector.available()[0]:
        return None
    names = [f.name for f in fields(Samples)]
    kept = [name for name in names if keep is None or name in keep]
    c1s = {float(c.c1) for _, _, c in pieces}
    constant = keep is not None and "c1" in kept and len(c1s) == 1  # one value of c1: a broadcast view, no array
    kept = [name for name in kept if not (constant and name == "c1")]
    dest = [kept.index(name) if name in kept else -1 for name in names]
    out, state = np.empty((len(kept), n + 1)), [ym0, vm0]
    chunks = range(0, n + 1, SAMPLES_CHUNK)
    times = lambda base: np.minimum(start + np.arange(base, min(n + 1, base + SAMPLES_CHUNK)) * h, stop)  # as the loop
    # the first row of each later piece: t + 1e-6·h >= its start, as the loop's while advances
    firsts = [n + 1] * (len(pieces) - 1)
    for base in chunks if len(pieces) > 1 else ():
        shifted = times(base) + 1e-6 * h
        at = np.searchsorted(shifted, [piece[0] for piece in pieces[1:]], side="left").tolist()
        firsts = [f if i == len(shifted) else min(f, base + i) for f, i in zip(firsts, at)]
    bounds = np.maximum.accumulate([0, *firsts, n + 1]).tolist()
    for base in chunks:
        t = times(base)
        r = np.asarray(r_block(t), dtype=float)
        for j, (_, p, c) in enumerate(pieces):
            a, b = max(base, bounds[j]), min(base + len(t), bounds[j + 1])
            if b > a and not vector.samples_piece(p, c, smc.transition_matrix(c.am1, c.am2, h), t, r, base, a, b,
                                                  dest, state, out):
                return None
    rows = iter(out)
    table = [next(rows) if name in kept else None for name in names]
    if constant:
        table[names.index("c1")] = np.broadcast_to(np.array(sorted(c1s)), (n + 1,))
    return table


def equivalent_surface(t, ym, vm, r, w, p, c) -> float:
    """S/δ that holds perfect tracking inside the layer: the equivalent control u_eq makes ÿ = ÿm,

    u_eq = (M·ÿm + F(M, ẏm))/gain − d(t, ym) with ÿm = −am1·ym − am2·ẏm + bm·r, and the layer law
    u = −(w/q1)·S/δ gives S/δ = −q1·u_eq/w.
    """
    M = cylinder.mass(ym, p)
    u_eq = (M * (-c.am1 * ym - c.am2 * vm + c.bm * r) + cylinder.friction(M, vm, p)) / p.gain \
        - cylinder.disturbance(t, ym, p)
    return -c.q1 * u_eq / w


def _window(s: Samples, window):
    return (s.t >= window[0] - 1e-12) & (s.t <= window[1] + 1e-12)


def gain_limit(gamma: float, coupling: str, h: float, dead_time: float = 0.0) -> float:
    """(g·h)_crit for the coupling plus an actuator dead time τ (deadtime.py; closed forms for τ = 0).

    NoBoundaryError when no gain g > 0 is stable: the step is too long for the surface slope (with one
    step of delay and no dead time, γ = c1·h >= 2/3, where (1 − 3γ/2)/(1 − γ/2)² is <= 0 or undefined).
    """
    D = delay_of(coupling, h, dead_time)
    try:
        limit = critical_gain(gamma, coupling) if dead_time == 0.0 else deadtime.critical_gain(gamma, D)
    except (ZeroDivisionError, ValueError):  # unstable already at the smallest gain
        limit = 0.0
    if not limit > 0:
        longest = f" (h < {2.0 / 3.0 * h / gamma:.3g} s here)" if dead_time == 0.0 and D == 1 and gamma > 0 else ""
        raise NoBoundaryError(f"h = {h:g} s is too long for the loop: c1·h = {gamma:.3g} with {D:g} step(s) of "
                              f"feedback delay leaves no stable gain, so no boundary layer δ > 0 stops the "
                              f"chattering; use a shorter step{longest}")
    return limit


def delay_of(coupling: str, h: float, dead_time: float = 0.0) -> float:
    """D: the feedback delay in steps, the coupling's (0 or 1) plus τ/h."""
    return deadtime.delay_steps(1 if coupling_of(coupling) == "delay" else 0, dead_time, h)


def delta_min_from(s: Samples, h: float, coupling: str, window, dead_time=0.0) -> tuple[float, int]:
    """(δ_min, index of the worst sample) = max over the window of b·K·h/(g·h)_crit(c1·h)."""
    idx = _indices(_window(s, window))
    c1 = s.c1[idx]
    if len(c1) and (c1 == c1[0]).all():  # one piece: one limit
        crit = gain_limit(float(c1[0]) * h, coupling, h, dead_time)
    else:
        c1s, which = np.unique(c1, return_inverse=True)  # one limit per value of c1 (a few pieces)
        crit = np.array([gain_limit(c * h, coupling, h, dead_time) for c in c1s.tolist()])[which]
    values = s.bK[idx] * h
    values /= crit  # in place: the same quotients, one array fewer
    k = int(np.argmax(values))
    return float(values[k]), idx.start + k if isinstance(idx, slice) else int(idx[k])


def _indices(mask):
    """The True positions of a mask: a slice when they are one run (a window of increasing times: no copies)."""
    n = int(np.count_nonzero(mask))
    first = int(np.argmax(mask)) if n else 0
    return slice(first, first + n) if n and mask[first:first + n].all() else np.nonzero(mask)[0]


def delta_min_theory(h, plant, controller, coupling, r, window, *, start=None, ym0=0.0, vm0=0.0,
                     dead_time=0.0) -> float:
    """Frozen-coefficient δ_min for step h: no simulation, only the reference-model trajectory.

    plant: cylinder.CylinderParams, controller: smc.ControllerParams, coupling: 'none', 'delay',
    'gauss-seidel' or 'jacobi' (see coupling_of); r: r(t); window = (t_from, t_to) over which the
    maximum is taken; the reference model starts at `start` (default t_from) from (ym0, vm0).
    """
    start = window[0] if start is None else start
    s = samples(((start, plant, controller),), r, start, window[1], h, ym0, vm0)
    return delta_min_from(s, h, coupling, window, dead_time)[0]


def growth_exponent(s: Samples, delta: float, h: float, coupling: str, window, dead_time=0.0) -> float:
    """Λ: Σ ln ρ_k of the frozen loop from the worst sample (M minimum) on, while ρ_k > 1.

    The e-folds the sampled mode gains after it is seeded at the M minimum, before the gain falls back
    below the limit; 0 when δ is above the frozen-coefficient limit.
    """
    _, k0 = delta_min_from(s, h, coupling, window, dead_time)
    mask = _window(s, window)
    end = len(mask) - 1 - int(np.argmax(mask[::-1]))  # the window's last sample
    G = s.bK[k0:end + 1] * h / delta
    gamma = float(s.c1[k0]) * h
    if dead_time == 0.0:  # in chunks, up to the first that falls back below the limit (each ρ_k on its own)
        rho = []
        for i in range(0, len(G), GROWTH_CHUNK):
            rho.append(spectral_radius(G[i:i + GROWTH_CHUNK], gamma, coupling))
            if (rho[-1] <= 1.0).any():
                break
        rho = np.concatenate(rho) if rho else np.zeros(0)
    else:
        D = delay_of(coupling, h, dead_time)
        rho = []
        for value in G.tolist():
            rho.append(deadtime.spectral_radius(value, gamma, D))
            if rho[-1] <= 1.0:
                break
        rho = np.array(rho)
    stop = np.nonzero(rho <= 1.0)[0]
    return float(np.log(rho[:stop[0] if len(stop) else len(rho)]).sum())


def surface_model(s: Samples, delta: float, h: float, coupling: str, dead_time=0.0, sign_law=False) -> np.ndarray:
    """S_k of the sampled layer loop linearised about perfect tracking, along the trajectory s.

    The error obeys the ZOH recursion of the module docstring with the held acceleration
    a_k = −b_k·K_k·(sat(S_j/δ) − σ̄_k), σ̄_k = (σ_k + σ_(k+1))/2 the equivalent surface value over
    the step (j = k, or k − 1 with delay; a dead time splits the step, deadtime.recursion); e = ė = 0
    at the first sample. No plant, no FMU: the time-varying gain b·K, the drift of the equivalent
    control and the saturation are all it keeps. sign_law: the discontinuous law of Theorem 3.1.
    """
    return model_run(s, delta, h, coupling, dead_time, sign_law)[0]


def model_run(s: Samples, delta, h, coupling, dead_time=0.0, sign_law=False):
    """(S_k, e_k) of surface_model's recursion."""
    return deadtime.recursion(s.bK, s.sigma, s.c1, delta, h, delay_of(coupling, h, dead_time), sign_law,
                              *((s.w, s.vm, s.q2ff) if sign_law else ()))


def model_chatters(s: Samples, delta: float, h: float, coupling: str, window, dead_time=0.0) -> bool:
    """The metrics' chattering rule applied to surface_model's S over the window."""
    D = delay_of(coupling, h, dead_time)
    w0 = int(np.searchsorted(s.t, window[0], side="left"))  # s.t >= window[0] from here on (t increases)
    return chattering(deadtime.recursion_burst(s.bK, s.sigma, s.c1, delta, h, D, w0, burst_steps(D)))


def delta_min_model(s: Samples, h: float, coupling: str, window, rel_tol=0.005, dead_time=0.0) -> float:
    """δ_min of the linearised time-varying model: bisection of model_chatters below the frozen limit."""
    frozen, _ = delta_min_from(s, h, coupling, window, dead_time)
    chatters = lambda d: model_chatters(s, d, h, coupling, window, dead_time)
    lo = frozen / 2
    for _ in range(40):
        if chatters(lo):
            break
        lo /= 2
    else:
        steps = int(np.count_nonzero(s.t[1:] >= window[0] - 1e-12))
        why = short_window(steps, delay_of(coupling, h, dead_time), h) or \
            f" (the frozen-coefficient limit is {frozen:.3g}): the model of this loop does not chatter at any δ"
        raise NoBoundaryError(f"no chattering even at delta={lo:.3g} in the time-varying model{why}")
    hi = frozen * 1.05
    for _ in range(40):
        if not chatters(hi):
            break
        hi *= 1.5
    else:
        raise NoBoundaryError(f"still chattering at delta={hi:.3g} in the time-varying model ({hi / frozen:.3g} times "
                              f"the frozen-coefficient limit {frozen:.3g}): no chatter-free δ")
    return bisect_boundary(chatters, lo, hi, rel_tol, check=False).value


def scenario_samples(scenario, h: float | None = None, keep=None):
    """(Samples, window, loop) of a validated scenario at step h (default master.step); keep: as samples'."""
    lp = loop(scenario)
    m = scenario.master
    h = m.step if h is None else h
    transient = scenario.metrics.transient if scenario.metrics is not None else 0.0
    window = (m.start_time + transient, m.stop_time)
    pieces = tuple((piece.start, piece.plant, piece.controller) for piece in lp.pieces)
    return samples(pieces, lp.r, m.start_time, m.stop_time, h, lp.x0[2], lp.x0[3], lp.r_block, keep), window, lp


def theory_for(scenario, h: float | None = None, coupling: str | None = None, model=False, dead_time=None) -> dict:
    """The frozen-coefficient δ_min for a validated Scenario (parameters, events, r, window from it).

    h defaults to master.step, coupling to the master's algorithm and order, dead_time to the plant's.
    The window is [start + metrics.transient, stop]; parameter events apply from the first sample at or
    after them. With model, also the time-varying model's δ_min ("delta_min_model") and the e-folds the
    frozen loop gains at it ("efolds"): slower, a Python loop over the samples per bisection step.
    """
    h = scenario.master.step if h is None else h
    coupling = coupling_of(coupling or scenario.master.algorithm)
    s, window, lp = scenario_samples(scenario, h, THEORY_FIELDS)  # the fields read here, no more
    tau = lp.dead_time if dead_time is None else dead_time
    delta, k = delta_min_from(s, h, coupling, window, tau)
    extra = {}
    if model:
        d_model = delta_min_model(s, h, coupling, window, dead_time=tau)
        extra = {"delta_min_model": d_model, "efolds": growth_exponent(s, d_model, h, coupling, window, tau)}
    return {**extra, "delta_min": delta, "h": h, "coupling": coupling, "window": window, "dead_time": tau,
            "t_worst": float(s.t[k]), "ym_worst": float(s.ym[k]), "bK_worst": float(s.bK[k]),
            "gh_crit": gain_limit(float(s.c1[k]) * h, coupling, h, tau)}
