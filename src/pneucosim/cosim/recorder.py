"""Records chosen variables every `every` communication steps, plus the last point: to a CSV file, or
in memory when no file is given (the Python API's run without a results folder).

Rows are written to the file as they come (flushed on close), so memory does not grow with the
number of steps and a failed run keeps its partial trace.
Row at t_k holds the outputs after the step that ended at t_k (the first row: after initialisation).
A run that an FMU ended early (Execution.stopped) also gets its last completed point, as a full run
gets its last point: the values after that step are kept until the next row is written.

Integer (and Enumeration) and Boolean variables are recorded as well: in the CSV as integers and
0/1, in the structured array (trace()) as int32 and bool fields, the other columns float.

Decimation aliases per-step phenomena (a value alternating every step looks constant when every
10th step is kept), so variables listed in `output.envelope` also get `<name>:min` and `<name>:max`
columns: the extremes over every step since the previous row.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .observer import Observer


def decimation(interval: float | None, h: float) -> int:
    """Steps between rows: interval/h rounded (default interval max(h, 1 ms)), at least 1."""
    interval = max(h, 1e-3) if interval is None else interval
    return max(1, round(interval / h))


def _integer(x) -> str:
    return str(int(x))


def _boolean(x) -> str:
    return "1" if x else "0"


FORMATS = {"Integer": _integer, "Enumeration": _integer, "Boolean": _boolean}  # repr for Real: exact
NUMBERS = {"Integer": lambda x: float(int(x)), "Enumeration": lambda x: float(int(x)),  # the CSV's value,
           "Boolean": lambda x: 1.0 if x else 0.0}                                      # read back
DTYPES = {"Integer": "int32", "Enumeration": "int32", "Boolean": "bool"}


class _Memory:
    """A csv.writer stand-in for the header; the recorder keeps the rows as floats (the values the CSV
    would hold read back, without the text in between): float tuples from the per-step loop, whole
    arrays of rows from the compiled loop's blocks, in order."""

    def __init__(self):
        self.header, self.rows, self.blocks = None, [], []

    def writerow(self, row):
        self.header = list(row)

    def add_block(self, rows):
        self._flush()
        self.blocks.append(rows)

    def _flush(self):
        if self.rows:
            self.blocks.append(np.array(self.rows, dtype=float).reshape(len(self.rows), -1))
            self.rows = []

    def data(self):
        self._flush()
        width = len(self.header)
        return np.concatenate(self.blocks) if self.blocks else np.zeros((0, width))


class Recorder(Observer):
    """path None: rows kept in memory (trace() returns them); else streamed to the CSV file at path."""

    def __init__(self, path: Path | None, every: int):
        self.path, self.every = (None if path is None else Path(path)), every
        self.rows = 0
        self.fh = None
        self.memory = _Memory() if path is None else None
        self.dtypes = None  # the trace's field types, from post_init

    def reads(self, plan):
        return list(plan.recorded)

    def post_init(self, ex, t):
        self.refs = list(ex.plan.recorded)
        kinds = [ex.plan.infos[r[0]].variables[r[1]].type for r in self.refs]
        self.formats = [repr] + [FORMATS.get(kind, repr) for kind in kinds]
        self.real = all(f is repr for f in self.formats)  # the common case: one repr per value
        self.numbers = [float] + [NUMBERS.get(kind, float) for kind in kinds]
        self.dtypes = [float] + [DTYPES.get(kind, float) for kind in kinds] + [float] * 2 * len(ex.plan.scenario.output.envelope)
        self.slots = [ex.buffer(r) for r in self.refs]
        self.envelope = list(ex.plan.scenario.output.envelope)
        self.wide = [ex.buffer(r) for r in self.envelope]
        if self.memory is None:
            self.fh = open(self.path, "w", newline="")
            self.writer = csv.writer(self.fh)
        else:
            self.writer = self.memory
        names = [".".join(r) for r in ex.plan.scenario.output.envelope]
        self.writer.writerow(["time"] + [".".join(r) for r in self.refs]
                             + [f"{n}:{side}" for n in names for side in ("min", "max")])
        self.lo = [values[i] for values, i in self.wide]  # the first row: the initial values
        self.hi = list(self.lo)
        self._write(t)
        self.n = ex.grid.n
        self.written, self.held = 0, None  # the step of the last row; (k, row values) not yet written

    def _reset(self):
        self.lo = [float("inf")] * len(self.wide)
        self.hi = [float("-inf")] * len(self.wide)

    def _write(self, t):
        self._row([t] + [values[i] for values, i in self.slots])

    def _row(self, values):
        """One row (floats); then the extremes start again, so each row covers the steps since the last one."""
        if self.memory is not None:
            extremes = tuple(x for pair in zip(self.lo, self.hi) for x in pair)
            numbers = map(float, values) if self.real else (f(x) for f, x in zip(self.numbers, values))
            self.memory.rows.append((*numbers, *extremes))
            self.rows += 1
            self._reset()
            return
        extremes = [repr(x) for pair in zip(self.lo, self.hi) for x in pair]  # repr: exact in the CSV
        if self.real:
            self.writer.writerow([repr(x) for x in values] + extremes)
        else:
            self.writer.writerow([f(x) for f, x in zip(self.formats, values)] + extremes)
        self.rows += 1
        self._reset()

    def _extend(self, seen):
        """Widen the extremes by a block of steps (rows of the envelope variables)."""
        self.lo = [min(a, b) for a, b in zip(self.lo, seen.min(axis=0).tolist())]
        self.hi = [max(a, b) for a, b in zip(self.hi, seen.max(axis=0).tolist())]

    def post_step(self, ex, k, t):
        for j, (values, i) in enumerate(self.wide):
            x = values[i]
            if x < self.lo[j]:
                self.lo[j] = x
            if x > self.hi[j]:
                self.hi[j] = x
        if k % self.every == 0 or k == self.n:
            self._write(t)
            self.written = k
        elif self.every > 1:
            self.held = (k, [t] + [values[i] for values, i in self.slots])

    def post_block(self, ex, block):
        """The block's rows at once: the selected steps' values and the extremes of each row's steps, as
        arrays (the same values as post_step's row by row); written as one piece of CSV text, or kept."""
        ks = np.arange(block.k0 + 1, block.k1 + 1)  # the step index of each row after it
        rows = np.flatnonzero((ks % self.every == 0) | (ks == self.n))
        values = np.column_stack([block.post_times] + [block.values(r) for r in self.refs])
        wide = np.column_stack([block.values(r) for r in self.envelope]) if self.envelope else None
        end = int(rows[-1]) + 1 if len(rows) else 0  # the steps up to the block's last row
        if len(rows):
            table = values[rows]
            if wide is not None:
                table = np.column_stack([table, self._extremes(wide[:end], rows)])
            self._rows(table)
            self.written = int(ks[rows[-1]])
        if wide is not None and end < len(ks):
            self._extend(wide[end:])
        if end < len(ks):
            self.held = (int(ks[-1]), values[-1].tolist())

    def _extremes(self, wide, rows):
        """(lo, hi) of every envelope variable for each row: over the steps since the row before, the first
        row's widened by the extremes carried from before the block (min and max as _extend takes them)."""
        starts = np.concatenate(([0], rows[:-1] + 1))
        carried = [np.full((len(rows), wide.shape[1]), np.inf), np.full((len(rows), wide.shape[1]), -np.inf)]
        carried[0][0], carried[1][0] = self.lo, self.hi
        lo, hi = np.minimum.reduceat(wide, starts, axis=0), np.maximum.reduceat(wide, starts, axis=0)
        lo = np.where(lo < carried[0], lo, carried[0])  # builtin min(a, b): b only when b < a
        hi = np.where(hi > carried[1], hi, carried[1])
        self._reset()
        return np.stack([lo, hi], axis=2).reshape(len(rows), -1)  # lo, hi of each variable in turn

    def _rows(self, table):
        """Rows of floats (time, the recorded values, the extremes) into memory or the CSV file."""
        self.rows += len(table)
        if self.memory is not None:
            if not self.real:
                table = table.copy()
                for j, f in enumerate(self.numbers[:len(self.refs) + 1]):
                    if f is not float:
                        table[:, j] = [f(x) for x in table[:, j].tolist()]
            self.memory.add_block(table)
            return
        formats = None if self.real else self.formats + [repr] * (table.shape[1] - len(self.formats))
        lines = (",".join(map(repr, row)) for row in table.tolist()) if formats is None else \
            (",".join([f(x) for f, x in zip(formats, row)]) for row in table.tolist())
        self.fh.write("".join(line + "\r\n" for line in lines))  # csv.writer's lines: no quoting needed

    def post_terminate(self, ex, error):
        stop = getattr(ex, "stopped", None)
        if stop and self.written != stop["step"] and self.held and self.held[0] == stop["step"]:
            self._row(self.held[1])  # the last completed point of a run an FMU ended
        if self.fh is not None:
            self.fh.close()

    def trace(self):
        """The recorded rows as a structured array (see structured); from memory or from the file."""
        if self.memory is not None:
            if self.memory.header is None:
                return None
            return structured(self.memory.header, self.memory.data(), self.dtypes)
        return structured(*read_trace(self.path), self.dtypes) if self.path.exists() else None


def read_trace(path: Path):
    """(column names, numpy array) of a trace CSV."""
    import numpy as np
    with open(path) as fh:
        names = next(csv.reader(fh))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return names, data


def structured(names, data, dtypes=None):
    """A numpy structured array with one field per column name ('time', 'plant.y', ...): float, or the
    given dtype of each column (Recorder.dtypes: int32 and bool for Integer and Boolean variables)."""
    import numpy as np
    out = np.empty(len(data), dtype=list(zip(names, dtypes or [float] * len(names))))
    for i, name in enumerate(names):
        out[name] = data[:, i]
    return out
