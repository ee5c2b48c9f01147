"""The compiled loop's side in Python: blocks of steps in C (kernel.py), the observers' block hooks
once per block (observer.py, block mode).

kernel.c makes each step's calls as the run's schedule lists them (cosim/schedule.py: the same
(op, unit) items the Python loop interprets). A block runs from a start (0, an observer's stop such as
an event's step, or the step after the last block) for at most BLOCK_STEPS steps; the grid's last
step always runs alone, with its own step size.
The step that leaves a watched value not finite and the steps before it reach the observers as two
blocks; a failed FMI call raises the instance's error after the observers have seen every step
before it. An FMU that asks to stop hands its step to Execution.stop_requested: when it did the whole
step (cosim/stops.py; every FMI 3.0 request), the rest of the schedule completes the step in Python,
its tapped values are written into its row (CompiledLoop.capture) and shown to the observers as a
block of one step. Execution.k (set through Execution.at_step) follows the Python loop's meaning (the
step being run, n after the last).
"""
from __future__ import annotations

from functools import partial

import numpy as np

from ..errors import StopRequested
from . import kernel
from .observer import overrides

BLOCK_STEPS = 4096  # rows of taps per block: a few hundred kB, one Python round per 4096 steps


def run_blocks(ex, coupling):
    """The compiled loop over the run's schedule (coupling: schedule.Coupling): blocks of steps in C,
    the block hooks once per block."""
    obs, plan, grid = ex.observers, ex.plan, ex.grid
    drives = list(dict.fromkeys(r for o in obs for r in o.drives(plan)))
    read = list(dict.fromkeys([r for o in obs for r in o.reads(plan)] + [r for o in obs for r in o.watches(plan)]))
    itaps = [r for r in read if ex.kind(r) in ("int", "bool")]  # Integer and Boolean, after the Real taps
    taps = [r for r in read if r not in itaps]
    watch = sorted({taps.index(r) for o in obs for r in o.watches(plan)})
    loop = kernel.CompiledLoop(coupling.units, coupling.items(), [ex.buffer(r) for r in drives],
                               [ex.buffer(r) for r in taps], watch, BLOCK_STEPS, ex.gets, [ex.buffer(r) for r in itaps])
    columns = ({r: i for i, r in enumerate(drives)}, {r: i for i, r in enumerate(taps + itaps)})
    pre = [o.pre_block for o in obs if overrides(o, "pre_block")]
    post = [o.post_block for o in obs if overrides(o, "post_block")]
    n, h, t0 = grid.n, grid.h, grid.start
    starts = sorted({k for o in obs for k in o.stops(ex) if 0 < k < n} | ({n - 1} - {0}))  # the last step alone
    k = 0
    while k < n:
        while starts and starts[0] <= k:
            starts.pop(0)
        k1 = min(starts[0] if starts else n, k + BLOCK_STEPS)
        times = t0 + np.arange(k, k1 + 1) * h  # t0 + k·h from the integer k, as grid.time
        if k1 == n:
            times[-1] = grid.stop
        block = Block(k, times, loop.drive, loop.tap, columns)
        ex.at_step(k)
        for hook in pre:
            hook(ex, block)
        step = h if k1 < n else grid.step(n - 1)
        done, outcome = loop.run(t0, h, step, k, k1 - k)
        if outcome == kernel.NOT_FINITE:  # the steps before, then the step that left a watched value
            _post(ex, post, block.rows(0, done - 1))
            _post(ex, post, block.rows(done - 1, done))
        else:
            _post(ex, post, block.rows(0, done))
        if isinstance(outcome, tuple):
            unit, call, status = outcome
            ex.at_step(k + done)
            try:
                unit.fmu.fail(call, status, float(times[done]), step)
            except StopRequested as stop:  # a completed step ends the run after it, else before it
                ex.stop_requested(stop, partial(_show_row, ex, loop, post, block, done))
                return None
        k += done
    ex.at_step(n)


def _show_row(ex, loop, post, block, i):
    """Row i of the block, a step completed in Python (cosim/stops.py), to the observers: the Integer and
    Boolean reads, the tapped values into the row, the row as a block of its own."""
    ex.fetch_discrete(ex, block.k0 + i + 1, None)
    loop.capture(i)
    _post(ex, post, block.rows(i, i + 1))


def _post(ex, hooks, block):
    if block.k1 > block.k0:
        ex.at_step(block.k1 - 1)
        for hook in hooks:
            hook(ex, block)


class Block:
    """Steps k0 .. k1-1 of a run in block mode (observer.py). times holds t_k0 .. t_k1; row i of drive
    is written into the driven inputs before step k0 + i, row i of the taps holds the read values after
    it. Views into the loop's arrays: valid only during the hook that receives them."""

    def __init__(self, k0, times, drive, tap, columns):
        self.k0, self.k1 = k0, k0 + len(times) - 1
        self.times = times
        self._drive, self._tap, self._columns = drive, tap, columns

    @property
    def pre_times(self):
        """t_k before each step: t_k0 .. t_(k1-1)."""
        return self.times[:-1]

    @property
    def post_times(self):
        """t_(k+1) after each step: t_(k0+1) .. t_k1."""
        return self.times[1:]

    def drive(self, ref):
        """The writable column of a driven input (a ref of some observer's drives(plan))."""
        return self._drive[:self.k1 - self.k0, self._columns[0][ref]]

    def values(self, ref):
        """The values of a read ref after each step of the block."""
        return self._tap[:self.k1 - self.k0, self._columns[1][ref]]

    def rows(self, a: int, b: int) -> "Block":
        """The steps k0 + a .. k0 + b - 1 as a block of their own."""
        return Block(self.k0 + a, self.times[a:b + 1], self._drive[a:b], self._tap[a:b], self._columns)
