"""Master-side signal sources that drive unconnected inputs, evaluated at each communication point.

    constant  value
    sine      offset + amplitude·sin(ω·t + phase), ω from `frequency` (Hz) or `omega` (rad/s)
    step      `before` for t < time, `after` from t >= time
    pulse     square wave: `high` on [start + k·period, start + k·period + width), else `low`
    table     piecewise in `points` [[t, value], ...]: `interpolation` hold (default) or linear;
              constant before the first and after the last point

The paper's r(t) = sin(0.5πt) is {type: sine, frequency: 0.25}; the experiment's 50 mm forward
then back is {type: pulse, high: 50, width: 3, period: 6} or a table with hold.
"""
from __future__ import annotations

import bisect
import math

from . import validate as v
from .errors import ScenarioError

KINDS = {
    "constant": {"value": None},
    "sine": {"amplitude": 1.0, "frequency": None, "omega": None, "phase": 0.0, "offset": 0.0},
    "step": {"time": None, "before": 0.0, "after": 1.0},
    "pulse": {"low": 0.0, "high": 1.0, "period": None, "width": None, "start": 0.0},
    "table": {"points": None, "interpolation": "hold"},
}
SIGNAL_KEYS = ("type",) + tuple(sorted({k for spec in KINDS.values() for k in spec}))


def make_signal(spec: dict, path: str):
    """Validate a signal spec (already a mapping with 'type') and return f(t) -> float."""
    kind = v.string(spec.get("type"), f"{path}.type", tuple(KINDS))
    allowed = ("type", *KINDS[kind])
    v.mapping(spec, path, allowed)
    p = {k: spec.get(k, default) for k, default in KINDS[kind].items()}
    if kind == "table":
        return _table(p, path)
    if kind == "sine":
        if (p["frequency"] is None) == (p["omega"] is None):
            raise ScenarioError(f"{path}: a sine needs exactly one of frequency (Hz) or omega (rad/s)")
        omega = (2 * math.pi * v.number(p["frequency"], f"{path}.frequency")
                 if p["omega"] is None else v.number(p["omega"], f"{path}.omega"))
        amp, phase, off = (v.number(p[k], f"{path}.{k}") for k in ("amplitude", "phase", "offset"))
        return lambda t: off + amp * math.sin(omega * t + phase)
    for key, value in p.items():
        if value is None:
            raise ScenarioError(f"{path}.{key}: required for a {kind} signal")
        positive = kind == "pulse" and key in ("period", "width")
        p[key] = v.number(value, f"{path}.{key}", positive=positive)
    if kind == "constant":
        return lambda t, c=p["value"]: c
    if kind == "step":
        return lambda t: p["after"] if t >= p["time"] else p["before"]
    if p["width"] > p["period"]:
        raise ScenarioError(f"{path}.width: must be <= period ({p['period']:g}), got {p['width']:g}")

    def pulse(t):
        if t < p["start"]:
            return p["low"]
        phase = math.fmod(t - p["start"], p["period"])
        return p["high"] if phase < p["width"] else p["low"]
    return pulse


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

    def table(t):
        i = bisect.bisect_right(ts, t) - 1
        if i < 0:
            return ys[0]
        if mode == "hold" or i == len(ts) - 1:
            return ys[i]
        return ys[i] + (ys[i + 1] - ys[i]) * (t - ts[i]) / (ts[i + 1] - ts[i])
    return table
