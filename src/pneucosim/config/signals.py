"""Master-side signal sources that drive unconnected inputs, evaluated at each communication point.

    constant  value
    sine      offset + amplitude·sin(ω·t + phase), ω from `frequency` (Hz) or `omega` (rad/s)
    step      `before` for t < time, `after` from t >= time
    pulse     square wave: `high` on [start + k·period, start + k·period + width), else `low`
    table     piecewise in `points` [[t, value], ...]: `interpolation` hold (default) or linear;
              constant before the first and after the last point

The paper's r(t) = sin(0.5πt) is {type: sine, frequency: 0.25}; the experiment's 50 mm forward
then back is {type: pulse, high: 50, width: 3, period: 6} or a table with hold.

The formulas themselves are plain functions in fmu_src/signal_math.py, shared with the SignalSource
FMU; here they are validated (one-line errors naming the key) and bound to their parameters.
source_parameters() gives the SignalSource parameters of a spec (used by the SSP export).
"""
from __future__ import annotations

import functools
import math

from ..errors import ScenarioError
from ..fmu_src import signal_math as sm
from . import checks as v

KINDS = {
    "constant": {"value": None},
    "sine": {"amplitude": 1.0, "frequency": None, "omega": None, "phase": 0.0, "offset": 0.0},
    "step": {"time": None, "before": 0.0, "after": 1.0},
    "pulse": {"low": 0.0, "high": 1.0, "period": None, "width": None, "start": 0.0},
    "table": {"points": None, "interpolation": "hold"},
}
SIGNAL_KEYS = ("type",) + tuple(sorted({k for spec in KINDS.values() for k in spec}))
FORMULAS = {"constant": sm.constant, "sine": sm.sine, "step": sm.step, "pulse": sm.pulse,
            "table": sm.table}


def make_signal(spec: dict, path: str):
    """Validate a signal spec (already a mapping with 'type') and return f(t) -> float."""
    kind, params = parse_signal(spec, path)
    return functools.partial(FORMULAS[kind], **params)


def make_block_signal(spec: dict, path: str):
    """Validate a signal spec and return f(ts) -> values for a numpy array of times: the values of
    make_signal's f at each time, to the bit (the same operations in the same order; sin is math.sin)."""
    import numpy as np

    kind, params = parse_signal(spec, path)
    if kind == "sine":
        amplitude, omega, phase, offset = (params[k] for k in ("amplitude", "omega", "phase", "offset"))
        return lambda ts: offset + amplitude * np.fromiter(map(math.sin, (omega * ts + phase).tolist()), float, len(ts))
    if kind == "constant":
        return lambda ts: np.full(len(ts), params["value"], dtype=float)
    scalar = functools.partial(FORMULAS[kind], **params)
    return lambda ts: np.fromiter(map(scalar, ts.tolist()), float, len(ts))


def parse_signal(spec: dict, path: str) -> tuple[str, dict]:
    """Validate a signal spec; (type, keyword arguments of its signal_math formula).

    A sine's frequency becomes omega; a table's points become times, values and interpolation.
    """
    kind = v.string(spec.get("type"), f"{path}.type", tuple(KINDS))
    allowed = ("type", *KINDS[kind])
    v.mapping(spec, path, allowed)
    p = {k: spec.get(k, default) for k, default in KINDS[kind].items()}
    if kind == "table":
        return kind, _table(p, path)
    if kind == "sine":
        if (p["frequency"] is None) == (p["omega"] is None):
            raise ScenarioError(f"{path}: a sine needs exactly one of frequency (Hz) or omega (rad/s)")
        omega = (2 * math.pi * v.number(p["frequency"], f"{path}.frequency")
                 if p["omega"] is None else v.number(p["omega"], f"{path}.omega"))
        amp, phase, off = (v.number(p[k], f"{path}.{k}") for k in ("amplitude", "phase", "offset"))
        return kind, {"amplitude": amp, "omega": omega, "phase": phase, "offset": off}
    for key, value in p.items():
        if value is None:
            raise ScenarioError(f"{path}.{key}: required for a {kind} signal")
        positive = kind == "pulse" and key in ("period", "width")
        p[key] = v.number(value, f"{path}.{key}", positive=positive)
    if kind == "pulse" and p["width"] > p["period"]:
        raise ScenarioError(f"{path}.width: must be <= period ({p['period']:g}), got {p['width']:g}")
    return kind, p


def source_parameters(spec: dict, path: str) -> dict:
    """The SignalSource FMU parameters (fmu_src/signal_source.py) that reproduce a signal spec."""
    kind, p = parse_signal(spec, path)
    out = {"kind": sm.KINDS[kind]}
    if kind == "step":
        out.update(step_time=p["time"], before=p["before"], after=p["after"])
    elif kind == "table":
        n = len(p["times"])
        if n > sm.TABLE_POINTS:
            raise ScenarioError(f"{path}.points: the SignalSource FMU holds at most "
                                f"{sm.TABLE_POINTS} points, got {n}")
        out.update(points=n, interpolation=p["interpolation"])
        for i, (t, y) in enumerate(zip(p["times"], p["values"]), 1):
            out.update({f"t{i}": t, f"y{i}": y})
    else:
        out.update(p)
    return out


def _table(p, path):
    mode = v.string(p["interpolation"], f"{path}.interpolation", ("hold", "linear"))
    if p["points"] is None:
        raise ScenarioError(f"{path}.points: required for a table signal, e.g. [[0, 0], [1, 50]]")
    points = v.sequence(p["points"], f"{path}.points")
    if not points:
        raise ScenarioError(f"{path}.points: give at least one [time, value] pair")
    ts, ys = [], []
    for i, pair in enumerate(points):
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(f"{path}.points[{i}]: expected [time, value], got {pair!r}")
        ts.append(v.number(pair[0], f"{path}.points[{i}][0]"))
        ys.append(v.number(pair[1], f"{path}.points[{i}][1]"))
        if i and ts[i] <= ts[i - 1]:
            raise ScenarioError(f"{path}.points[{i}][0]: times must increase strictly")
    return {"times": ts, "values": ys, "interpolation": sm.INTERPOLATIONS[mode]}
