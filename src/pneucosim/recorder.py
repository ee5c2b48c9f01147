"""Streams chosen variables to a CSV file every `every` communication steps, plus the last point.

Rows are written as they come (the file is line-buffered by the csv module and flushed on close),
so memory does not grow with the number of steps and a failed run keeps its partial trace.
Row at t_k holds the outputs after the step that ended at t_k (the first row: after initialisation).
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
        self.fh = open(self.path, "w", newline="")
        self.writer = csv.writer(self.fh)
        self.writer.writerow(["time"] + [".".join(r) for r in self.refs])
        self._write(t)
        self.n = ex.grid.n

    def _write(self, t):
        self.writer.writerow([repr(t)] + [repr(values[i]) for values, i in self.slots])
        self.rows += 1

    def post_step(self, ex, k, t):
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
