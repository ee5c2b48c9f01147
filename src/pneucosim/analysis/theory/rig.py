"""δ_min(h) of the rig's sampled layer loop for a scenario: the linear loop of each friction regime
(rig_loop: the linearisation about a hold, the sampled law, the loop delay) and the finite-amplitude
cycle of the sliding loop (rig_cycle: harmonic balance), at the window's instant of largest b·K.

Which limit a run sees (theory_for): where the *sticking* loop is stable the bristles can hold the
piston at rest, and a cycle can still live at a finite amplitude, which the step's transient reaches
(rig_cycle). If one exists at δ_sticking (the least δ at which the bristles hold), δ_min is the largest
δ with a cycle (δ_cycle, the slow valve); if none does, the sliding loop's limit (the fast and baseline
valves: their rings while the piston slides towards the hold). The choice between the two is checked
against the measurement (docs/rig.md), the limits themselves are derived: no constant is fitted.
The names of rig_loop and rig_cycle are this module's too (the rig theory's one face).
No FMU, no fmpy, no scipy.integrate: the physics is fmu_src's.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from threadpoolctl import threadpool_limits

from ...cosim import vector
from ...errors import NoBoundaryError
from ...fmu_src import rig, smc
from . import theory
from .loop import RIG, loop
from .rig_cycle import (CYCLE_AMPLITUDES, band_amplitude, cycle_exists, cycle_radii, cycle_radius,
                        delta_min_cycle, friction_damping, friction_dampings, saturation_gain)
from .rig_loop import (N_STATE, REGIMES, SCAN_RATIO, Linear, SampledLoop, balanced_flow_gain, delta_min,
                       equivalent_lag, hold_point, linearise)

__all__ = ["CYCLE_AMPLITUDES", "N_STATE", "REGIMES", "SCAN_RATIO", "Linear", "SampledLoop",
           "balanced_flow_gain", "band_amplitude", "cycle_exists", "cycle_radii", "cycle_radius", "delta_min",
           "delta_min_cycle", "equivalent_lag", "friction_damping", "friction_dampings", "hold_point",
           "layer_warning", "linearise", "saturation_gain", "single_threaded", "static_error", "theory_for",
           "worst_instant"]


def _orbit(phi, am1: float, bm: float, r, state) -> tuple[np.ndarray, np.ndarray]:
    """(ym, vm) of the reference model before each step, r[k] held over step k (smc.reference_step), from
    state = [ym, vm], advanced past the last step: cosim/vector.c's loop, else the same one in Python."""
    fast = vector.reference_orbit(phi, am1, bm, r, state)
    if fast is not None:
        return fast
    ym, vm = np.empty(len(r)), np.empty(len(r))
    y, v = state
    for k, rk in enumerate(r.tolist()):
        ym[k], vm[k] = y, v
        y, v = smc.reference_step(y, v, rk, phi, am1, bm)
    state[:] = [y, v]
    return ym, vm


def worst_instant(lp, window, grid: float):
    """(t, ym, piece, K) where b·K is largest over the window (the first such), on the reference orbit
    (y = ym, v = vm, e = 0) sampled every `grid` seconds from the loop's start, the reference advanced
    exactly (smc) with the parameters of the piece in force at each sample; the bound smc.bound over each
    piece's samples as one array."""
    n = int(math.floor((lp.t1 - lp.t0) / grid + 1e-9))
    t = lp.t0 + np.arange(n + 1) * grid
    r = np.asarray(lp.r_block(t), dtype=float)
    which = np.full(n + 1, len(lp.pieces) - 1)  # the first piece with start <= t < end, else the last
    for i in reversed(range(len(lp.pieces))):
        which[(lp.pieces[i].start <= t) & (t < lp.pieces[i].end)] = i
    bK, K, ym = np.full(n + 1, -1.0), np.empty(n + 1), np.empty(n + 1)
    state = [lp.x0[2], lp.x0[3]]
    edges = [0, *(np.flatnonzero(np.diff(which)) + 1).tolist(), n + 1]
    for a, b in zip(edges[:-1], edges[1:]):  # runs of samples in one piece
        piece = lp.pieces[which[a]]
        c, p = piece.controller, piece.plant
        phi = smc.transition_matrix(c.am1, c.am2, grid)
        ym[a:b], vm = _orbit(phi, c.am1, c.bm, r[a:b], state)
        K[a:b] = smc.bound(ym[a:b], vm, r[a:b], ym[a:b], vm, 0.0, c) / c.q1
        bK[a:b] = 1000.0 * p.kappa / p.M0 * K[a:b]
    inside = np.flatnonzero(t >= window[0] - 1e-12)
    if inside.size == 0:
        return None
    k = int(inside[np.argmax(bK[inside])])
    return float(t[k]), float(ym[k]), lp.pieces[which[k]], float(K[k])


def single_threaded(function):
    """function with its BLAS and LAPACK calls on one thread: the rig's matrices are 10×10, where the pools'
    threads (numpy's and scipy's, each its own) only wake and spin against each other, 5–10× slower."""
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with threadpool_limits(1, "blas"):
            return function(*args, **kwargs)
    return wrapper


@single_threaded
def theory_for(scenario, h: float | None = None, coupling: str | None = None, dead_time=None) -> dict:
    """The rig's δ_min for a validated scenario with a PneumaticRig, at the window's instant of largest b·K
    with the loop delay D (the coupling's plus τ/h): δ_cycle where a finite-amplitude cycle of the sliding
    loop (harmonic balance) exists at the sticking loop's limit, else the sliding loop's δ_min(h, D) (the
    module docstring). `regime` says which binds ("cycle" or "sliding"); delta_min_sliding,
    delta_min_sticking and delta_min_cycle (0 where not computed) are given beside (docs/rig.md compares
    them with the measurement).
    The same keys as theory.theory_for, delta_min_model equal to delta_min (there is no time-varying
    model of the rig), and T_a, the equivalent lag of the sliding loop."""
    m = scenario.master
    h = m.step if h is None else h
    coupling = theory.coupling_of(coupling or m.algorithm)
    lp = loop(scenario, RIG)
    tau = lp.dead_time if dead_time is None else dead_time
    transient = scenario.metrics.transient if scenario.metrics is not None else 0.0
    window = (m.start_time + transient, m.stop_time)
    t, ym, piece, K = worst_instant(lp, window, min(h, 1e-3))
    D = theory.delay_of(coupling, h, tau)
    found = {regime: linearise(piece.plant, piece.controller, ym, regime, lp.x0[0], K) for regime in REGIMES}
    lin = found["sliding"]
    limits = {regime: delta_min(found[regime], h, D) for regime in REGIMES}
    held = limits["sticking"] or lin.bK * h * 1e-3  # 0: the bristles hold at every δ down to delta_min's floor
    cycle = delta_min_cycle(lin, piece.plant, h, D, held, limits["sliding"]) if held < limits["sliding"] else 0.0
    regime = "cycle" if cycle > held else "sliding"
    delta = cycle if regime == "cycle" else limits["sliding"]
    p, c = piece.plant, piece.controller
    return {"delta_min": delta, "delta_min_model": delta, "h": h, "coupling": coupling, "window": window,
            "dead_time": tau, "t_worst": t, "ym_worst": ym, "bK_worst": lin.bK, "regime": regime,
            "delta_min_sliding": limits["sliding"], "delta_min_sticking": limits["sticking"],
            "delta_min_cycle": cycle, "T_a": equivalent_lag(lin), "static_error_per_delta": static_error(1.0, K, p, c)}


def static_error(delta: float, K: float, p: rig.RigParams, c: smc.ControllerParams) -> float:
    """|e| [mm] at which the layer law's force κ·K·|S|/δ, with S = c1·e at rest, just holds the Coulomb
    friction F_c: δ·F_c/(κ·K·c1). A held piston settles within it (it sticks once the force is below F_s)."""
    return delta * p.F_c / (p.kappa * K * c.c1)


def layer_warning(scenario) -> str | None:
    """A warning when the controller's δ lies below the rig's linear δ_min at the scenario's step (the
    valve's limit, or the sampling's where that is larger), or when no δ is stable: the loop will keep a limit cycle."""
    lp = loop(scenario, RIG)
    if any(pc.controller.law != smc.LAW_SAT for pc in lp.pieces):
        return None
    try:
        th = theory_for(scenario)
    except NoBoundaryError as exc:
        return f"{exc} (docs/theory.md, the rig)"
    delta = min(pc.controller.delta for pc in lp.pieces)
    if delta >= th["delta_min"]:
        return None
    ideal = th["bK_worst"] * th["h"] / theory.critical_gain(0.0, th["coupling"])
    limit = "the valve's" if th["delta_min"] > 1.5 * ideal else "the sampling's"
    return (f"delta = {delta:g} lies below the rig's delta_min = {th['delta_min']:.4g} mm/s at h = {th['h']:g} s "
            f"({limit} limit: valve lag T_a = {1e3 * th['T_a']:.3g} ms, b*K = {th['bK_worst']:.4g} at t = "
            f"{th['t_worst']:.3g} s; the sampling alone would need {ideal:.4g}): the loop will keep a limit "
            f"cycle (docs/theory.md, the rig)")
