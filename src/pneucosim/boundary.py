"""The observed chattering boundary: the smallest boundary layer δ that does not chatter, for a step h.

bisect_boundary is a pure bisection in log δ on any monotone predicate (True = chattering, which holds
for small δ). delta_min_observed runs the co-simulation (runner.run, no files) at each trial δ and
judges it with the metrics' chattering rule (metrics.CHATTERING_RULE); a run that diverges counts as
chattering. The bracket defaults to a band around the frozen-coefficient theory (theory.py) and is
widened until it really brackets the boundary.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from . import runner, scenario as scenario_mod
from .errors import DivergenceError


@dataclass(frozen=True)
class Boundary:
    """lo chatters, hi does not, hi/lo <= 1 + rel_tol; value is their geometric mean."""

    lo: float
    hi: float
    calls: int
    trials: tuple = field(default=(), compare=False)  # ((δ, chattering), ...) in call order
    above: dict | None = field(default=None, compare=False)  # metrics of the run at δ = hi, if known

    @property
    def value(self) -> float:
        return math.sqrt(self.lo * self.hi)

    def __float__(self) -> float:
        return self.value


def bisect_boundary(predicate, lo: float, hi: float, rel_tol: float = 0.02, *, check=True) -> Boundary:
    """Bisect in log δ until hi/lo <= 1 + rel_tol; predicate(δ) -> True if chattering (monotone).

    With check, the ends are evaluated first and must satisfy predicate(lo) and not predicate(hi).
    """
    if not 0 < lo < hi:
        raise ValueError(f"bisect_boundary: need 0 < lo < hi, got lo={lo!r}, hi={hi!r}")
    if not rel_tol > 0:
        raise ValueError(f"bisect_boundary: rel_tol must be > 0, got {rel_tol!r}")
    trials = []

    def judge(delta):
        verdict = bool(predicate(delta))
        trials.append((delta, verdict))
        return verdict

    if check:
        if not judge(lo):
            raise ValueError(f"bisect_boundary: lo={lo:g} does not chatter; lower it")
        if judge(hi):
            raise ValueError(f"bisect_boundary: hi={hi:g} chatters; raise it")
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        if judge(mid):
            lo = mid
        else:
            hi = mid
    return Boundary(lo, hi, len(trials), tuple(trials))


def with_step(s, h: float, algorithm: str | None = None, overrides=()):
    """A copy of a validated scenario with master.step = h (and the algorithm, further overrides).

    An output.interval below h is raised to h (it only decimates the trace).
    """
    values = {"master.step": h}
    if s.output.interval is not None and s.output.interval < h:
        values["output.interval"] = h
    if algorithm is not None:
        values["master.algorithm"] = algorithm
    values.update(scenario_mod.parse_override(item) for item in overrides)
    return scenario_mod.with_values(s, values)


def trial_metrics(s, delta: float, fmu_dir=None) -> dict:
    """Run the scenario with the controller's δ = delta; its metrics (a divergence counts as chattering)."""
    ref = s.metrics.boundary
    trial = scenario_mod.with_values(s, {".".join(ref): float(delta)})
    try:
        return runner.run(trial, None, trace=False, plot=False, fmu_dir=fmu_dir).metrics
    except DivergenceError as exc:
        return {"chattering": True, "diverged": str(exc)}


def chatters(s, delta: float, fmu_dir=None) -> bool:
    """Run the scenario with the controller's δ = delta; True if the chattering rule fires."""
    return bool(trial_metrics(s, delta, fmu_dir)["chattering"])


def _bracket(predicate, lo, hi, widen=2.0, tries=6):
    """Widen [lo, hi] geometrically until predicate(lo) and not predicate(hi)."""
    for _ in range(tries):
        if predicate(lo):
            break
        lo /= widen
    else:
        raise ValueError(f"delta_min_observed: no chattering even at delta={lo:g}")
    for _ in range(tries):
        if not predicate(hi):
            break
        hi *= widen
    else:
        raise ValueError(f"delta_min_observed: still chattering at delta={hi:g}")
    return lo, hi


def delta_min_observed(s, h: float, algorithm: str | None = None, *, lo=None, hi=None, rel_tol=0.02,
                       overrides=(), fmu_dir=None) -> Boundary:
    """The observed δ_min of scenario s at step h (and algorithm), by co-simulation and bisection.

    The default bracket is [0.5, 1.1] x the frozen-coefficient theory for this h and coupling
    (theory.theory_for); it is widened when it does not bracket the boundary.
    """
    trial = with_step(s, h, algorithm, overrides)
    if lo is None or hi is None:
        from .theory import theory_for
        guess = theory_for(trial)["delta_min"]
        lo = 0.5 * guess if lo is None else lo
        hi = 1.1 * guess if hi is None else hi
    cache = {}  # δ -> metrics of that run

    def predicate(delta):
        if delta not in cache:
            cache[delta] = trial_metrics(trial, delta, fmu_dir)
        return bool(cache[delta]["chattering"])

    lo, hi = _bracket(predicate, lo, hi)
    result = bisect_boundary(predicate, lo, hi, rel_tol)
    trials = tuple((d, bool(m["chattering"])) for d, m in cache.items())
    return Boundary(result.lo, result.hi, len(cache), trials, above=cache[result.hi])
