"""The coupling algorithms as data: the single definition of the calls of one communication step.

A schedule is a tuple of operations over the units in stepping order (plan.order), built once per run
from the plan (of_plan):

    SET_INPUTS    copy the unit's links (each connected input slot <- its source's output slot, in the
                  scenario's connection order), then set_reals of its Real input port
    DO_STEP       do_step(t_k, h) of the unit
    READ_OUTPUTS  get_reals of the unit's Real output port

    gauss-seidel  for each unit in order: SET_INPUTS, DO_STEP, READ_OUTPUTS. A later unit sees the new
                  outputs of an earlier one within the same step.
    jacobi        SET_INPUTS of every unit, then DO_STEP of every unit, then READ_OUTPUTS of every unit:
                  every input gets the outputs at t_k.

docs/timing.md lists the schedules of a 2- and a 3-unit system and the feedback delay they give.
Three consumers interpret the same schedule, so the algorithm is written nowhere else: the Python loop
(Coupling.step_function), the completion of a step in which an FMU asked to stop (Coupling.after: the
operations after that unit's DO_STEP, cosim/stops.py) and the compiled loop (kernel.c, which receives
the schedule as an array of (op, unit) items: kernel.CompiledLoop). An operation's code is the index
of its call in fmi.protocol.LOOP_CALLS (set_reals, do_step, get_reals), which is also how kernel.c
reports a failed call.
"""
from __future__ import annotations

import ctypes
from typing import NamedTuple

from ..config.models import ALGORITHMS
from ..fmi.protocol import LOOP_CALLS

SET_INPUTS, DO_STEP, READ_OUTPUTS = 0, 1, 2  # = LOOP_CALLS.index of set_reals, do_step, get_reals
NAMES = ("set", "step", "read")  # how docs/timing.md writes the operations


class Op(NamedTuple):
    """One operation of a step: its code, the unit's index in the stepping order and, for SET_INPUTS,
    the links into the unit as (source output, input) refs; () for the other two."""

    code: int
    unit: int
    links: tuple = ()


def schedule(algorithm: str, order, connections=()) -> tuple[Op, ...]:
    """The operations of one step of the algorithm over the units in order (instance names);
    connections: (source ref, input ref) pairs, refs being (instance, variable)."""
    into = {name: tuple((src, dst) for src, dst in connections if dst[0] == name) for name in order}
    sets = [Op(SET_INPUTS, i, into[name]) for i, name in enumerate(order)]
    steps = [Op(DO_STEP, i) for i in range(len(order))]
    reads = [Op(READ_OUTPUTS, i) for i in range(len(order))]
    if algorithm == "gauss-seidel":
        return tuple(op for unit in zip(sets, steps, reads) for op in unit)
    if algorithm == "jacobi":
        return (*sets, *steps, *reads)
    raise ValueError(f"algorithm: expected one of {', '.join(ALGORITHMS)}, got {algorithm!r}")


def of_plan(plan) -> tuple[Op, ...]:
    """The schedule of a plan (cosim.system.Plan): its algorithm over plan.order and its connections."""
    s = plan.scenario
    return schedule(s.master.algorithm, plan.order, tuple(s.connections))


def describe(ops, order) -> str:
    """The schedule as docs/timing.md writes it: "set a, step a, read a, ..."."""
    return ", ".join(f"{NAMES[op.code]} {order[op.unit]}" for op in ops)


class Coupling:
    """A schedule over one run's units (master.Unit records in stepping order): each operation as a
    prepared call (links, function, args, unit, call), the links copied before the function is called,
    and a status above warning sent to the unit's instance's fail(call, status, t, h)."""

    def __init__(self, ops, units):
        self.ops = tuple(ops)
        self.units = list(units)
        self._t, self._h = ctypes.c_double(), ctypes.c_double()  # reused: every call returns before the next
        self.calls = [self._prepared(op, units[op.unit]) for op in self.ops]

    def _prepared(self, op, u):
        call = LOOP_CALLS[op.code]
        if op.code == SET_INPUTS:
            return u.links, u.set_real, u.set_args, u.fmu, call
        if op.code == DO_STEP:
            return (), u.do_step, (u.component, self._t, self._h, 1), u.fmu, call
        return (), u.get_real, u.get_args, u.fmu, call

    def at(self, t: float, h: float):
        """The step's time and size for the do_step calls that follow."""
        self._t.value, self._h.value = t, h

    def step_function(self):
        """The Python loop's step(t, h): every call of the schedule in order."""
        calls, at = self.calls, self.at

        def step(t, h):
            at(t, h)
            for links, function, args, fmu, call in calls:
                for dst, i, src, j in links:
                    dst[i] = src[j]
                status = function(*args)
                if status > 1:
                    fmu.fail(call, status, t, h)
        return step

    def after(self, instance: str) -> list:
        """The prepared calls after the DO_STEP of the named instance's unit: what is left of a step
        when that do_step returned."""
        i = next(n for n, op in enumerate(self.ops) if op.code == DO_STEP and self.units[op.unit].fmu.name == instance)
        return self.calls[i + 1:]

    def items(self) -> list[tuple[int, int]]:
        """The schedule as kernel.c reads it: (op, unit index) pairs."""
        return [(op.code, op.unit) for op in self.ops]
