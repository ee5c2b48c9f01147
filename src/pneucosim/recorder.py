"""Streams chosen variables to a CSV file every `every` communication steps, plus the last point.

Rows are written as they come (the file is line-buffered by the csv module and flushed on close),
so memory does not grow with the number of steps and a failed run keeps its partial trace.
Row at t_k holds the outputs after the step that ended at t_k (the first row: after initialisation).

Decimation aliases per-step phenomena (a value alternating every step looks constant when every
10th step is kept), so variables listed in `output.envelope` also get `<name>:min` and `<name>:max`
columns: the extremes over every step since the previous row.
"""
from __future__ import annotations

import csv
from pathlib import Path

from .master import Observer


def decimation(interval: float | None, h: float) -> int:
    """Steps between rows: interval/h rounded (default interval max(h, 1 ms)), at least 1."""
    interval = max(h, 1e-3) if interval is None else interval
    return max(1, round(interval / h))


class Recorder(Observer):
    def __init__(self, path: Path, every: int):
        self.path, self.every = Path(path), every
        self.rows = 0

    def reads(self, plan):
        return list(plan.recorded)

    def post_init(self, ex, t):
        self.refs = list(ex.plan.recorded)
        self.slots = [ex.buffer(r) for r in self.refs]
        self.wide = [ex.buffer(r) for r in ex.plan.scenario.output.envelope]
        self.fh = open(self.path, "w", newline="")
        self.writer = csv.writer(self.fh)
        names = [".".join(r) for r in ex.plan.scenario.output.envelope]
        self.writer.writerow(["time"] + [".".join(r) for r in self.refs]
                             + [f"{n}:{side}" for n in names for side in ("min", "max")])
        self.lo = [values[i] for values, i in self.wide]  # the first row: the initial values
        self.hi = list(self.lo)
        self._write(t)
        self.n = ex.grid.n

    def _reset(self):
        self.lo = [float("inf")] * len(self.wide)
        self.hi = [float("-inf")] * len(self.wide)

    def _write(self, t):
        """One row; then the extremes start again, so each row covers the steps since the last one."""
        extremes = [repr(x) for pair in zip(self.lo, self.hi) for x in pair]
        self.writer.writerow([repr(t)] + [repr(values[i]) for values, i in self.slots] + extremes)
        self.rows += 1
        self._reset()

    def post_step(self, ex, k, t):
        for j, (values, i) in enumerate(self.wide):
            x = values[i]
            if x < self.lo[j]:
                self.lo[j] = x
            if x > self.hi[j]:
                self.hi[j] = x
        if k % self.every == 0 or k == self.n:
            self._write(t)

    def post_terminate(self, ex, error):
        if getattr(self, "fh", None):
            self.fh.close()


def read_trace(path: Path):
    """(column names, numpy array) of a trace CSV."""
    import numpy as np
    with open(path) as fh:
        names = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, data
