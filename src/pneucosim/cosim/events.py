"""Loop manipulators: master-side signals and timed events.

An event fires at the first communication point t_k >= its time (within a millionth of h, so
t = 3.0 with h = 1e-3 fires at k = 3000), before step k. It is never lost: an event inside the run
fires exactly once, and one at or after stop_time is recorded as not applied. When an FMU asks to
end the simulation, the log gets a row for that (target: the instance, value: stop, at its time and
step), and the events after it are recorded as not applied.
"""
from __future__ import annotations

import csv
from pathlib import Path

from ..files import atomic_write
from .system import checked_value
from .observer import Observer


class SignalDriver(Observer):
    """Writes every signal's value at t_k into its input buffer before step k (and at t0); in block
    mode the values of a whole block at once (vector.block_signal: the same values to the bit)."""

    def drives(self, plan):
        return [sig.target for sig in plan.scenario.signals]

    def post_init(self, ex, t):
        from . import vector
        signals = ex.plan.scenario.signals
        self.slots = [(ex.buffer(sig.target), sig.function()) for sig in signals]
        self.blocks = [(sig.target, vector.block_signal(sig)) for sig in signals]  # C formulas over the block
        self.pre_step(ex, 0, t)

    def pre_step(self, ex, k, t):
        for (values, slot), f in self.slots:
            values[slot] = f(t)

    def pre_block(self, ex, block):
        for ref, f in self.blocks:
            block.drive(ref)[:] = f(block.pre_times)


class EventApplier(Observer):
    """Applies scenario events and keeps their requested and applied times."""

    def __init__(self):
        self.log = []  # dicts: requested_time, applied_time, step, target, value
        self.pending = {}  # step -> [Event], from post_init (empty when a run stops before it)

    def post_init(self, ex, t):
        self.pending = {}
        for event in ex.plan.scenario.events:
            self.pending.setdefault(ex.grid.index_at_or_after(event.time), []).append(event)
        self.n = ex.grid.n

    def stops(self, ex):
        return list(self.pending)

    def pre_block(self, ex, block):
        self.pre_step(ex, block.k0, float(block.times[0]))

    def pre_step(self, ex, k, t):
        for event in self.pending.pop(k, ()):
            for ref, value in event.set:
                info = ex.plan.infos[ref[0]]
                ex.system.instances[ref[0]].set(ref[1], checked_value(info, ref[1], value, "event"))
                self.log.append({"requested_time": event.time, "applied_time": t, "step": k,
                                 "target": ".".join(ref), "value": value})

    def post_terminate(self, ex, error):
        stop = getattr(ex, "stopped", None)
        if stop:
            self.log.append({"requested_time": stop["time"], "applied_time": stop["time"], "step": stop["step"],
                             "target": stop["instance"], "value": "stop"})
        for _, events in sorted(self.pending.items()):
            for event in events:
                for ref, value in event.set:
                    self.log.append({"requested_time": event.time, "applied_time": "", "step": "",
                                     "target": ".".join(ref), "value": value})
        self.pending = {}

    def write(self, path: Path):
        with atomic_write(path, newline="") as fh:
            writer = csv.DictWriter(fh, ["requested_time", "applied_time", "step", "target", "value"])
            writer.writeheader()
            writer.writerows(self.log)
