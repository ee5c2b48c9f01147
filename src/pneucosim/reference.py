"""Continuous-time reference: the same closed loop with u evaluated continuously (no sampling).

    ẏ = v,   v̇ = cylinder.acceleration(t, y, v, u, plant)
    ẏm = vm, v̇m = −am1·ym − am2·vm + bm·r(t)
    u = smc.control(y, v, r(t), ym, vm, controller)[0]     at every instant, no hold

solved by scipy's solve_ivp (DOP853 by default, tight tolerances; see below). The plant and the law
are the functions of fmu_src (cylinder.py, smc.py), the very ones the FMUs run; only the sampling
differs. The reference model is integrated as its ODE (the FMU advances it exactly with r held, which
differs by O(h)).

A scenario maps onto the loop as follows: the one PneumaticCylinder and the one SlidingModeController
instance, their parameters overriding cylinder.PAPER_CYLINDER / smc.PAPER_CONTROLLER (plant y0, v0;
controller ym0, vm0; max_step is ignored), the signal driving the controller's r, and the events, each
applied at its exact time (the master applies it at the first communication point at or after it).
The integration is split at event times and at the jumps of step/pulse/table signals.

Why an explicit method: the friction jumps with sign(v). Implicit methods (Radau, BDF, and LSODA once
it switches to BDF) fail there. Started from rest (sign(0) = 0, no force) their Newton iteration keeps
the piston at v ~ 1e-20 while ym moves away (e reaches ~1 mm); at a velocity reversal where both sides
accelerate the same way, the implicit step equation has no solution for a band of step sizes, and the
solver creeps towards v = 0 without crossing (Stalled). Explicit methods step across, as the plant's
RK4 does; their cost grows with the layer gain b·K/δ (seconds for δ ~ 0.1 over a few seconds).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from .errors import ScenarioError, SimulationError
from .fmu_src import cylinder, smc

PLANT, CONTROLLER = "PneumaticCylinder", "SlidingModeController"
INITIAL = {PLANT: ("y0", "v0"), CONTROLLER: ("ym0", "vm0")}
IGNORED = {PLANT: ("max_step",), CONTROLLER: ()}


@dataclass(frozen=True)
class Loop:
    """The closed loop of a scenario: names, initial state, reference signal, parameter pieces."""

    plant_name: str
    controller_name: str
    x0: tuple            # (y0, v0, ym0, vm0)
    r: object            # r(t), 0 when no signal drives controller.r
    pieces: tuple        # ((t_start, t_end, CylinderParams, ControllerParams), ...) covering the run
    t0: float
    t1: float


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


def _instance(scenario, fmu):
    found = [i for i in scenario.instances if i.fmu == fmu]
    if len(found) != 1:
        raise ScenarioError(f"reference: needs exactly one instance of the built-in {fmu}, found {len(found)}")
    return found[0]


def _apply(params, initial, fmu, name, value, where):
    """Return (params, initial) with one scenario value set; law names map through smc.LAWS."""
    if name in IGNORED[fmu]:
        return params, initial
    if name in INITIAL[fmu]:
        return params, {**initial, name: float(value)}
    if name not in params._fields:
        raise ScenarioError(f"{where}: reference cannot map '{name}' of {fmu}")
    if name == "law":
        value = smc.LAWS[value] if isinstance(value, str) else int(value)
    else:
        value = float(value)
    return params._replace(**{name: value}), initial


def _check_connections(scenario, plant, ctrl):
    expected = {((plant, "y"), (ctrl, "y")), ((plant, "v"), (ctrl, "v")), ((ctrl, "u"), (plant, "u"))}
    if set(scenario.connections) != expected:
        raise ScenarioError("reference: only the standard loop (plant.y, plant.v -> controller; "
                            "controller.u -> plant.u) can be reproduced")


def loop(scenario) -> Loop:
    """Map a validated Scenario onto the continuous closed loop (see the module docstring)."""
    plant_i, ctrl_i = _instance(scenario, PLANT), _instance(scenario, CONTROLLER)
    _check_connections(scenario, plant_i.name, ctrl_i.name)
    values = {plant_i.name: (PLANT, cylinder.PAPER_CYLINDER), ctrl_i.name: (CONTROLLER, smc.PAPER_CONTROLLER)}
    initial = {"y0": 0.0, "v0": 0.0, "ym0": 0.0, "vm0": 0.0}
    params = {}
    for inst in (plant_i, ctrl_i):
        fmu, p = values[inst.name]
        for name, value in inst.parameters:
            p, initial = _apply(p, initial, fmu, name, value, f"fmus.{inst.name}.parameters.{name}")
        params[inst.name] = p
    m = scenario.master
    signal = next((s for s in scenario.signals if s.target == (ctrl_i.name, "r")), None)
    r = signal.function() if signal else (lambda t: 0.0)
    pieces, start = [], m.start_time
    for k, event in enumerate(e for e in scenario.events if e.time < m.stop_time):
        if event.time > start:
            pieces.append((start, event.time, params[plant_i.name], params[ctrl_i.name]))
            start = event.time
        for (inst, name), value in event.set:
            if inst not in values:
                raise ScenarioError(f"events[{k}]: reference cannot apply an event to '{inst}'")
            fmu = values[inst][0]
            params[inst], _ = _apply(params[inst], initial, fmu, name, value, f"events[{k}].set.{inst}.{name}")
    pieces.append((start, m.stop_time, params[plant_i.name], params[ctrl_i.name]))
    x0 = (initial["y0"], initial["v0"], initial["ym0"], initial["vm0"])
    return Loop(plant_i.name, ctrl_i.name, x0, r, tuple(pieces), m.start_time, m.stop_time)


def breakpoints(scenario, loop_: Loop) -> list:
    """Times inside the run where r jumps (step, pulse, table with hold), to split the integration."""
    signal = next((s for s in scenario.signals if s.target == (loop_.controller_name, "r")), None)
    if signal is None:
        return []
    spec = dict(signal.spec)
    kind, times = spec["type"], []
    if kind == "step":
        times = [float(spec["time"])]
    elif kind == "pulse":
        period, width, start = float(spec["period"]), float(spec["width"]), float(spec.get("start", 0.0))
        n = max(0, math.floor((loop_.t0 - start) / period))
        while start + n * period < loop_.t1:
            times += [start + n * period, start + n * period + width]
            n += 1
    elif kind == "table":
        times = [float(p[0]) for p in spec["points"]]
    return sorted(t for t in times if loop_.t0 < t < loop_.t1)


def rhs(t, x, p, c, r):
    """Right-hand side of the continuous closed loop, state x = (y, v, ym, vm)."""
    y, v, ym, vm = x
    rt = r(t)
    u = smc.control(y, v, rt, ym, vm, c)[0]
    return [v, cylinder.acceleration(t, y, v, u, p), vm, -c.am1 * ym - c.am2 * vm + c.bm * rt]


def _segments(scenario, lp: Loop):
    """(t_start, t_end, plant, controller) with the pieces further split at the signal's jumps."""
    cuts = breakpoints(scenario, lp)
    out = []
    for ta, tb, p, c in lp.pieces:
        edges = [ta] + [t for t in cuts if ta < t < tb] + [tb]
        out += [(a, b, p, c) for a, b in zip(edges[:-1], edges[1:])]
    return out


class Stalled(SimulationError):
    """The integration stopped advancing (an implicit method at the friction jump, see the module)."""


def _counted(limit, span):
    """rhs wrapped to raise Stalled after `limit` calls during which t advanced by less than span."""
    mark = [-np.inf, 0]  # time and call count when t last advanced by span

    def f(t, x, p, c, r):
        mark[1] += 1
        if t > mark[0] + span:
            mark[0], mark[1] = t, 0
        elif mark[1] > limit:
            raise Stalled(f"reference: no progress after {limit} evaluations at t={t:.9g}, v={x[1]:.3g}: "
                          "an implicit method cannot step across the friction jump at v = 0; use an "
                          "explicit method (the default DOP853)")
        return rhs(t, x, p, c, r)
    return f


def solve(scenario, t_eval, *, method="DOP853", rtol=1e-10, atol=1e-12, max_step=np.inf,
          max_calls=200_000) -> ReferenceResult:
    """Integrate the continuous loop of a scenario and sample it at the times t_eval (ascending).

    Raises Stalled when max_calls evaluations of the right-hand side advance t by less than 1e-6 of
    the run.
    """
    lp = loop(scenario)
    if any(c.law == smc.LAW_SIGN for _, _, _, c in lp.pieces):
        raise ScenarioError("reference: the sign law (Theorem 3.1) has no classical continuous solution "
                            "on S = 0; use law: sat")
    t_eval = np.asarray(t_eval, dtype=float)
    if np.any(t_eval < lp.t0 - 1e-12) or np.any(t_eval > lp.t1 + 1e-12) or np.any(np.diff(t_eval) < 0):
        raise ValueError("reference: t_eval must be ascending and inside [start_time, stop_time]")
    x, states, ctrl = np.array(lp.x0, float), np.empty((len(t_eval), 4)), [None] * len(t_eval)
    segments = _segments(scenario, lp)
    for n, (ta, tb, p, c) in enumerate(segments):
        sol = solve_ivp(_counted(max_calls, 1e-6 * (lp.t1 - lp.t0)), (ta, tb), x, method=method, rtol=rtol, atol=atol, dense_output=True,
                        args=(p, c, lp.r), max_step=max_step)
        if not sol.success:
            raise SimulationError(f"reference: solve_ivp failed on [{ta:g}, {tb:g}]: {sol.message}")
        last = n == len(segments) - 1
        idx = np.nonzero((t_eval >= ta) & ((t_eval <= tb) if last else (t_eval < tb)))[0]
        if len(idx):
            states[idx] = sol.sol(t_eval[idx]).T
            for i in idx:
                ctrl[i] = c
        x = sol.y[:, -1]
    return _result(t_eval, states, ctrl, lp.r)


def _result(t, states, ctrl, r) -> ReferenceResult:
    y, v, ym, vm = states.T
    u, e, S = (np.empty(len(t)) for _ in range(3))
    for i in range(len(t)):
        u[i], e[i], S[i], _ = smc.control(y[i], v[i], r(t[i]), ym[i], vm[i], ctrl[i])
    return ReferenceResult(t, y, v, ym, vm, u, e, S)


def write_trace(path, result: ReferenceResult, plant="plant", controller="controller") -> Path:
    """Write the reference like the co-simulation's trace.csv (time, y, v, ym, e, u, S columns)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = [("y", result.y, plant), ("v", result.v, plant), ("ym", result.ym, controller),
               ("e", result.e, controller), ("u", result.u, controller), ("S", result.S, controller)]
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time"] + [f"{inst}.{name}" for name, _, inst in columns])
        for i, t in enumerate(result.t):
            writer.writerow([repr(float(t))] + [repr(float(col[i])) for _, col, _ in columns])
    return path


def reference_trace(scenario, path, interval=None, **options) -> ReferenceResult:
    """Solve on the grid start, start + interval, ..., stop (default output.interval or 1 ms), write it."""
    m = scenario.master
    interval = interval or scenario.output.interval or max(m.step, 1e-3)
    n = max(1, math.ceil((m.stop_time - m.start_time) / interval - 1e-6))
    t = np.minimum(m.start_time + interval * np.arange(n + 1), m.stop_time)
    lp = loop(scenario)
    result = solve(scenario, t, **options)
    write_trace(path, result, lp.plant_name, lp.controller_name)
    return result
