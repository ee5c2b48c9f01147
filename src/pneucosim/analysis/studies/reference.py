"""Continuous-time reference: the same closed loop with u evaluated continuously (no sampling).

    ẏ = v,   v̇ = cylinder.acceleration(t, y, v, u, plant)
    ẏm = vm, v̇m = −am1·ym − am2·vm + bm·r(t)
    u = smc.control(y, v, r(t), ym, vm, controller)[0]     at every instant, no hold

solved by scipy's solve_ivp (DOP853 by default, tight tolerances; see below). The plant and the law
are the functions of fmu_src (cylinder.py, smc.py), the very ones the FMUs run; only the sampling
differs. The reference model is integrated as its ODE (the FMU advances it exactly with r held, which
differs by O(h)).

The scenario maps onto the loop as loop.py describes; the integration is split at event times and at
the jumps of step/pulse/table signals.

Why an explicit method: the friction jumps with sign(v). Implicit methods (Radau, BDF, and LSODA once
it switches to BDF) fail there. Started from rest (sign(0) = 0, no force) their Newton iteration keeps
the piston at v ~ 1e-20 while ym moves away (e reaches ~1 mm); at a velocity reversal where both sides
accelerate the same way, the implicit step equation has no solution for a band of step sizes, and the
solver creeps towards v = 0 without crossing (Stalled). Explicit methods step across, as the plant's
RK4 does; their cost grows with the layer gain b·K/δ (seconds for δ ~ 0.1 over a few seconds).

The rig (PneumaticRig, fmu_src/rig.py) has no jump: its friction is LuGre's, smooth but stiff (the
bristles relax at about 1e4 /s, the valves' pressure loops at 1e2-1e3 /s), so its loop, state
(x, v, p1, p2, z, σ1, σ̇1, σ2, σ̇2, ym, vm), is solved by a stiff method (LSODA by default, which
switches between Adams and BDF), with the rig's end stops left out (no shipped scenario reaches them).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ...errors import ScenarioError, SimulationError
from ...files import atomic_write
from ...fmu_src import cylinder, rig, smc
from ..theory.loop import RIG, Loop, breakpoints, loop, plant_model


@dataclass(frozen=True)
class ReferenceResult:
    """The continuous solution sampled on a time grid (arrays of equal length)."""

    t: np.ndarray
    y: np.ndarray
    v: np.ndarray
    ym: np.ndarray
    vm: np.ndarray
    u: np.ndarray
    e: np.ndarray
    S: np.ndarray


def rhs(t, x, p, c, r):
    """Right-hand side of the continuous closed loop, state x = (y, v, ym, vm)."""
    y, v, ym, vm = x
    rt = r(t)
    u = smc.control(y, v, rt, ym, vm, c)[0]
    return [v, cylinder.acceleration(t, y, v, u, p), vm, -c.am1 * ym - c.am2 * vm + c.bm * rt]


def rig_rhs(t, x, p, c, r):
    """Right-hand side of the continuous loop of the rig, state (rig state..., ym, vm)."""
    rt = r(t)
    y, v = rig.position_mm(x[0], r.y_offset, p), 1000.0 * x[1]
    u = smc.control(y, v, rt, x[9], x[10], c)[0]
    pc1, pc2 = rig.commands(u, p, rig.derived(p))
    return [*rig.derivatives(tuple(x[:9]), pc1, pc2, p, rig.derived(p)), x[10],
            -c.am1 * x[9] - c.am2 * x[10] + c.bm * rt]


def _segments(scenario, lp: Loop):
    """(t_start, t_end, plant, controller) with the pieces further split at the signal's jumps."""
    cuts = breakpoints(scenario, lp)
    out = []
    for piece in lp.pieces:
        edges = [piece.start] + [t for t in cuts if piece.start < t < piece.end] + [piece.end]
        out += [(a, b, piece.plant, piece.controller) for a, b in zip(edges[:-1], edges[1:])]
    return out


class Stalled(SimulationError):
    """The integration stopped advancing (an implicit method at the friction jump, see the module)."""


def _counted(limit, span, tick=None, fn=rhs):
    """fn (rhs, or rig_rhs) wrapped to raise Stalled after `limit` calls during which t advanced by less
    than span; tick(t) is told each time t advanced by span (the progress bar)."""
    mark = [-np.inf, 0]  # time and call count when t last advanced by span

    def f(t, x, p, c, r):
        mark[1] += 1
        if t > mark[0] + span:
            mark[0], mark[1] = t, 0
            if tick is not None:
                tick(t)
        elif mark[1] > limit:
            raise Stalled(f"reference: no progress after {limit} evaluations at t={t:.9g}, v={x[1]:.3g}: "
                          "an implicit method cannot step across the friction jump at v = 0; use an "
                          "explicit method (the default DOP853)" if fn is rhs else
                          f"reference: no progress after {limit} evaluations at t={t:.9g}")
        return fn(t, x, p, c, r)
    return f


def solve(scenario, t_eval, *, method="DOP853", rtol=1e-10, atol=1e-12, max_step=np.inf,
          max_calls=200_000, progress=False) -> ReferenceResult:
    """Integrate the continuous loop of a scenario and sample it at the times t_eval (ascending).

    Raises Stalled when max_calls evaluations of the right-hand side advance t by less than 1e-6 of
    the run. progress: a bar over the simulated time (progress.bar).
    """
    from ...progress import bar
    rig_loop = plant_model(scenario) == RIG
    lp = loop(scenario, plant_model(scenario))
    if rig_loop and method == "DOP853":
        method = "LSODA"
    if any(piece.controller.law == smc.LAW_SIGN for piece in lp.pieces):
        raise ScenarioError("reference: the sign law (Theorem 3.1) has no classical continuous solution "
                            "on S = 0; use law: sat")
    if any(piece.controller.law in (smc.LAW_IMPLICIT, smc.LAW_EQUIVALENT) for piece in lp.pieces):
        raise ScenarioError("reference: the implicit and equivalent laws are defined by their sampling step h "
                            "and have no continuous-time form; use law: sat")
    if lp.dead_time != 0.0:
        raise ScenarioError(f"reference: plant.dead_time = {lp.dead_time:g}: the continuous-time reference "
                            "has no dead time; allowed is 0")
    t_eval = np.asarray(t_eval, dtype=float)
    if np.any(t_eval < lp.t0 - 1e-12) or np.any(t_eval > lp.t1 + 1e-12) or np.any(np.diff(t_eval) < 0):
        raise ValueError("reference: t_eval must be ascending and inside [start_time, stop_time]")
    x = np.array(lp.x0, float)
    r = lp.r
    if rig_loop:
        p0 = lp.pieces[0].plant
        x = np.array([*rig.rest_state(p0, rig.derived(p0)), lp.x0[2], lp.x0[3]])
        r = _Signal(lp.r, lp.x0[0])
    segments = _segments(scenario, lp)
    with bar(lp.t1 - lp.t0, "s", show=progress, bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]") \
            as shown:
        states, ctrl = _integrate(segments, (x, r, rig_loop), t_eval, lp, (method, rtol, atol, max_step, max_calls),
                                  shown)
    if rig_loop:  # the rig's states -> y [mm], v [mm/s] from its piston position [m] and velocity [m/s]
        plants = [next(pc.plant for pc in lp.pieces if pc.controller is c) for c in ctrl]
        y = np.array([rig.position_mm(x0, lp.x0[0], pl) for x0, pl in zip(states[:, 0], plants)])
        states = np.column_stack([y, 1000.0 * states[:, 1], states[:, 9], states[:, 10]])
    return _result(t_eval, states, ctrl, lp.r)


def _integrate(segments, start, t_eval, lp, options, shown):
    """The states at t_eval and the controller parameters in force there, segment by segment, from
    start = (the initial state, r, whether the loop is the rig's)."""
    x, r, rig_loop = start
    method, rtol, atol, max_step, max_calls = options
    states, ctrl = np.empty((len(t_eval), len(x))), [None] * len(t_eval)
    span = 1e-6 * (lp.t1 - lp.t0)
    tick = None if shown.disable else (lambda t: shown.update(t - lp.t0 - shown.n)
                                       if t - lp.t0 - shown.n > 1e-3 * (lp.t1 - lp.t0) else None)
    for n, (ta, tb, p, c) in enumerate(segments):
        sol = solve_ivp(_counted(max_calls, span, tick, rig_rhs if rig_loop else rhs), (ta, tb), x, method=method,
                        rtol=rtol, atol=atol, dense_output=True, args=(p, c, r), max_step=max_step)
        if not sol.success:
            raise SimulationError(f"reference: solve_ivp failed on [{ta:g}, {tb:g}]: {sol.message}")
        last = n == len(segments) - 1
        idx = np.nonzero((t_eval >= ta) & ((t_eval <= tb) if last else (t_eval < tb)))[0]
        if len(idx):
            states[idx] = sol.sol(t_eval[idx]).T
            for i in idx:
                ctrl[i] = c
        x = sol.y[:, -1]
    return states, ctrl


class _Signal:
    """r(t) that also carries the rig's y_offset to rig_rhs."""

    def __init__(self, r, y_offset):
        self.r, self.y_offset = r, y_offset

    def __call__(self, t):
        return self.r(t)


def _result(t, states, ctrl, r) -> ReferenceResult:
    y, v, ym, vm = states.T
    u, e, S = (np.empty(len(t)) for _ in range(3))
    for i in range(len(t)):
        u[i], e[i], S[i], _ = smc.control(y[i], v[i], r(t[i]), ym[i], vm[i], ctrl[i])
    return ReferenceResult(t, y, v, ym, vm, u, e, S)


def write_trace(path, result: ReferenceResult, plant="plant", controller="controller") -> Path:
    """Write the reference like the co-simulation's trace.csv (time, y, v, ym, e, u, S columns)."""
    path = Path(path)
    columns = [("y", result.y, plant), ("v", result.v, plant), ("ym", result.ym, controller),
               ("e", result.e, controller), ("u", result.u, controller), ("S", result.S, controller)]
    with atomic_write(path, newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time"] + [f"{inst}.{name}" for name, _, inst in columns])
        for i, t in enumerate(result.t):
            writer.writerow([repr(float(t))] + [repr(float(col[i])) for _, col, _ in columns])
    return path


def output_times(scenario, interval=None) -> np.ndarray:
    """The grid start, start + interval, ..., stop (default output.interval, else max(h, 1 ms))."""
    m = scenario.master
    interval = interval or scenario.output.interval or max(m.step, 1e-3)
    n = max(1, math.ceil((m.stop_time - m.start_time) / interval - 1e-6))
    return np.minimum(m.start_time + interval * np.arange(n + 1), m.stop_time)


def reference_trace(scenario, path, interval=None, **options) -> ReferenceResult:  # options: solve()'s
    """Solve on output_times(scenario, interval) and write the trace to path."""
    lp = loop(scenario, plant_model(scenario))
    result = solve(scenario, output_times(scenario, interval), **options)
    write_trace(path, result, lp.plant_name, lp.controller_name)
    return result
