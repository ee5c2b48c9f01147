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


class BracketSearch:
    """The boundary of a monotone predicate near a prediction, found a round of k trials at a time.

        search = BracketSearch(guess)                   # e.g. the time-varying model's δ_min
        while not search.done:
            for δ in search.propose(k): search.record(δ, chatters(δ))
        lo, hi = search.bracket()                       # lo chatters, hi does not, hi/lo <= 1 + rel_tol

    The first round tries the k points nearest the guess on the grid guess·q^(m + 1/2), q just below
    1 + rel_tol, so two neighbours already meet the tolerance: a guess within ±1 % needs 2 trials.
    While one side of the boundary is unknown the next round steps away from the known side with a
    stride that doubles each round (1, 2, 4 ... grid cells); once bracketed, a round splits the bracket
    log-uniformly with as few of its k points as finish it. The bracket is always the lowest δ that did
    not chatter and the highest chattering δ below it, so a non-monotone trial cannot invert it.
    Widening stops at `reach` times the guess either way (ValueError once that δ has been tried).
    """

    def __init__(self, guess: float, rel_tol: float = 0.02, reach: float = 64.0):
        if not (guess > 0 and rel_tol > 0 and reach > 1):
            raise ValueError(f"BracketSearch: need guess > 0, rel_tol > 0, reach > 1; got {guess!r}, "
                             f"{rel_tol!r}, {reach!r}")
        self.guess, self.rel_tol, self.reach = guess, rel_tol, reach
        self.q = (1.0 + rel_tol) * (1.0 - 1e-9)  # a grid cell, a hair inside the tolerance
        self.results = {}  # δ -> chatters, in call order
        self.stride = 1

    def record(self, delta: float, chatters: bool) -> None:
        self.results[float(delta)] = bool(chatters)

    def bracket(self) -> tuple:
        """(lo, hi): hi the lowest δ that did not chatter, lo the highest chattering δ below it (or None)."""
        hi = min((d for d, c in self.results.items() if not c), default=None)
        lo = max((d for d, c in self.results.items() if c and (hi is None or d < hi)), default=None)
        return lo, hi

    @property
    def done(self) -> bool:
        lo, hi = self.bracket()
        return lo is not None and hi is not None and hi / lo <= 1.0 + self.rel_tol

    def propose(self, k: int = 1) -> list[float]:
        """The next round: up to k new δ to try (ascending); [] when done."""
        k = max(1, int(k))
        lo, hi = self.bracket()
        if lo is not None and hi is not None:
            ratio = hi / lo
            if ratio <= 1.0 + self.rel_tol:
                return []
            needed = max(1, math.ceil(math.log(ratio) / math.log(self.q) - 1e-9) - 1)
            n = min(k, needed)
            step = ratio ** (1.0 / (n + 1))
            return [lo * step ** i for i in range(1, n + 1)]
        if lo is None and hi is None:
            ms = sorted(range(-k, k), key=lambda m: (abs(m + 0.5), -m))[:k]  # 0, -1, 1, -2, ...
            return sorted(self.guess * self.q ** (m + 0.5) for m in ms)
        base, sign = (lo, 1) if hi is None else (hi, -1)
        limit = self.guess * self.reach ** sign  # the farthest δ tried on this side
        if (base - limit) * sign >= -1e-12 * limit:
            what = "still chattering" if sign > 0 else "no chattering even"
            raise ValueError(f"{what} at delta={base:.3g} ({base / self.guess:.3g} times the model's prediction "
                             f"{self.guess:.3g}): no boundary within a factor {self.reach:g} of it")
        points = [base * self.q ** (sign * self.stride * i) for i in range(1, k + 1)]
        self.stride *= 2
        clipped = sorted({min(d, limit) if sign > 0 else max(d, limit) for d in points})
        return clipped
