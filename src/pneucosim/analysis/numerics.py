"""Small numerics shared by the studies: bisection of a monotone predicate in log space, log-log slope.

bisect_boundary serves both the observed boundary (a co-simulation per trial, boundary.py) and the
time-varying model (a recursion per trial, theory.py); fit_order is the least-squares slope of
log(error) against log(h) used by the convergence study and the boundary report. numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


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


def fit_order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(h), over the finite positive pairs (nan if < 2)."""
    x, y = np.asarray(steps, float), np.asarray(errors, float)
    ok = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0]) if ok.sum() >= 2 else float("nan")
