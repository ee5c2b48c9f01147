"""The communication time grid: t_k = t0 + k·h from an integer k, never accumulated.

With n = ceil((stop − t0)/h − ε) steps, the points are t_k = t0 + k·h for k < n and t_n = stop
exactly: when (stop − t0) is not a multiple of h the last step is shorter, and a remainder below
ε·h (ε = 1e-6, rounding noise) is absorbed into the last step instead of making a sliver step.
The step passed to doStep is h for every step but the last, which is stop − t_(n−1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

EPS = 1e-6


@dataclass(frozen=True)
class Grid:
    start: float
    stop: float
    h: float

    @cached_property
    def n(self) -> int:
        """Number of communication steps."""
        return max(1, math.ceil((self.stop - self.start) / self.h - EPS))

    def time(self, k: int) -> float:
        return self.stop if k >= self.n else self.start + k * self.h

    def step(self, k: int) -> float:
        return self.h if k < self.n - 1 else self.stop - self.time(self.n - 1)

    def index_at_or_after(self, t: float) -> int:
        """The first k with t_k >= t (within ε·h), clipped to [0, n]."""
        return min(self.n, max(0, math.ceil((t - self.start) / self.h - EPS)))
