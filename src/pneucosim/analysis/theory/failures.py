"""How the studies word what failed, for the user: one line per failed pair, row or step.

The commonest failure of a study is a scenario too short for the chattering rule: its window after
the transient must hold the rule's burst window (16 steps of h, more with a long feedback delay,
cosim/metrics.py), else no δ can chatter and no boundary exists. short_window says so with the
numbers; errors.describe words any other failure without Python class names.
"""
from __future__ import annotations

from ...cosim.grid import Grid
from ...cosim.metrics import BURST_CHANGES, burst_steps


def window_steps(start: float, stop: float, transient: float, h: float) -> int:
    """The samples the metrics' window holds: the points t_k, k = 1 .. n, at or after start + transient."""
    grid = Grid(start, stop, h)
    if start + transient > stop:
        return 0
    return grid.n - max(1, grid.index_at_or_after(start + transient)) + 1


def short_window(steps: int, delay_steps: float, h: float) -> str:
    """'' when a window of `steps` samples holds the chattering rule's burst window at a feedback delay of
    delay_steps steps, else the clause ('; the window ... needs 16 ...') that says what is missing."""
    need = burst_steps(delay_steps)
    if steps >= need:
        return ""
    return (f"; the window after the transient holds {steps} step{'' if steps == 1 else 's'} of h = {h:g} s and "
            f"the chattering rule needs {need} ({BURST_CHANGES} sign changes of S within {need} consecutive steps): "
            f"make master.stop_time - master.start_time - metrics.transient at least {need * h:g} s")


def count(failed: int, total: int, what: str) -> str:
    """'2 of 2 pairs failed' (what: the plural, 'pairs', 'rows', 'steps', 'points')."""
    return f"{failed} of {total} {what} failed"
