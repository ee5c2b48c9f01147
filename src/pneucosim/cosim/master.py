"""The execution loop and its coupling algorithms.

Lifecycle of a run (Execution.run):
    System.started(): instantiate -> set parameters -> setup/enter/exit initialization
    read every output once (the initial exchange)
    observers.post_init(t0)
    for k in 0..n-1:  observers.pre_step(k, t_k) -> the schedule's calls of step (t_k, h_k) -> observers.post_step(k+1, t_(k+1))
    terminate -> free (always, also on error) -> observers.post_terminate(error or None)

An FMU that asks to end the simulation ends the run cleanly, in either loop and the same way for both
FMI versions: its do_step of step k raises StopRequested (fmi/protocol.py; FMI 2.0: fmi2DoStep returns
fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) says true; FMI 3.0: fmi3DoStep succeeds with
terminateSimulation). The run ends after step k - 1, or after step k when the FMU did the whole step
(FMI 2.0: fmi2LastSuccessfulTime = t_k + h; FMI 3.0: always): the master then completes it for the
whole system with the rest of the step's schedule and the observers see it (cosim/stops.py).
Execution.stop_requested keeps that end in Execution.stopped = {"instance", "time", "step"}; the
instances are terminated and freed, post_terminate gets no error (the observers read ex.stopped).
Every other failed call stays an error.

Algorithms (both fixed-step, zero-order hold on every connection): gauss-seidel (for each instance
in `order`: copy its connected inputs from the latest outputs, set them, do_step, read its outputs)
and jacobi (set every instance's inputs from the outputs at t_k, then step all, then read all). Their
single definition is the schedule of cosim/schedule.py, built once from the plan (Execution.schedule):
a list of (SET_INPUTS | DO_STEP | READ_OUTPUTS, unit) operations. Two loops interpret it, with the
same calls in the same order and bitwise equal results:

    compiled  (cosim/kernel.c, the default when a C compiler is available) blocks of up to BLOCK_STEPS
              steps in C; the observers run once per block on numpy arrays (observer.py, block mode).
    python    schedule.Coupling's step function, one Python call per step and the per-step hooks: used
              when an observer has only per-step hooks, an instance is not an FMIInstance (the test
              fakes), PNEUCOSIM_KERNEL=python, or the kernel cannot be compiled. Execution.loop says
              which ran.

Integer (and Enumeration) and Boolean outputs that an observer reads (the recorder: connections are
Real only) are fetched after every step with one get_integers / get_booleans per instance, after the
step's other calls: in C by the compiled loop, by fetch_discrete in the Python loop; a system without
them makes no such call.

Each instance's three calls of a step are prepared once (FMIInstance.prepared: function pointers with
fixed argument tuples), called directly with the status checked inline by the Python loop, and taken
with the same buffers by the compiled loop; only a failing call goes through the instance's error path
(fail, with the call's neutral name). An instance that is not an FMIInstance (the test fakes) is driven
through set_reals/do_step/get_reals instead.
"""
from __future__ import annotations

import time as wallclock
from typing import NamedTuple

from ..errors import BuildError, StopRequested
from ..fmi.protocol import Calls, FMIInstance
from .system import System
from .. import toolchain
from . import kernel
from .blocks import run_blocks
from .grid import Grid
from .observer import supports_blocks
from .schedule import SET_INPUTS, Coupling, of_plan
from .stops import finish_step, step_hooks

DISCRETE = {"Integer": "int", "Enumeration": "int", "Boolean": "bool"}  # buffer kind of non-Real reads


class Link(NamedTuple):
    """One connection as buffer slots: inputs[i] <- outputs[j] before the target's step."""

    inputs: object   # the target's input buffer (ctypes array)
    i: int
    outputs: object  # the source's output buffer
    j: int


# One instance in stepping order: the instance, the links into it, then the fields of its prepared calls
# (fmi.protocol.Calls), flat so that the hot loop unpacks a single tuple per instance.
Unit = NamedTuple("Unit", [("fmu", object), ("links", tuple), *Calls.__annotations__.items()])


def _method_calls(fmu, port_in, port_out):
    """Calls-shaped adapters over set_reals/do_step/get_reals, for instances that are not FMIInstances."""
    def set_real():
        fmu.set_reals(port_in)
        return 0

    def do_step(component, t, h, flag):
        fmu.do_step(t.value, h.value)
        return 0

    def get_real():
        fmu.get_reals(port_out)
        return 0
    return set_real, (), do_step, None, get_real, ()


class Execution:
    """One co-simulation run of a plan with a set of observers."""

    def __init__(self, plan, observers=(), factory=None, loop: str | None = None):
        """loop: "auto" (compiled when possible), "c" (compiled, else an error) or "python";
        None reads PNEUCOSIM_KERNEL (default auto)."""
        self.plan = plan
        self.wanted = toolchain.choice() if loop is None else loop
        if self.wanted not in toolchain.CHOICES:
            raise ValueError(f"loop: expected one of {', '.join(toolchain.CHOICES)}, got {loop!r}")
        self.loop = None  # "compiled" or "python" once the run has started
        m = plan.scenario.master
        self.grid = Grid(m.start_time, m.stop_time, m.step)
        self.observers = list(observers)
        self.system = System(plan) if factory is None else System(plan, factory)
        self.schedule = of_plan(plan)  # the calls of one step (cosim/schedule.py)
        self.coupling = None  # the schedule over the run's units (schedule.Coupling) once it has started
        self.k = 0
        self.stopped = None  # {"instance", "time", "step"} when an FMU asked to end the simulation
        self.wall_time = 0.0
        self._ports()

    def _ports(self):
        """Per instance: the outputs to read after each step (Real; Integer and Enumeration; Boolean:
        fetched with get_reals, get_integers, get_booleans) and the Real inputs to set before."""
        s = self.plan.scenario
        wanted = {kind: {name: [] for name in self.plan.infos} for kind in ("out", "int", "bool")}
        read = [r for o in self.observers for r in o.reads(self.plan) + o.watches(self.plan)]
        refs = [src for src, _ in s.connections] + read
        for ref in refs:
            kind = DISCRETE.get(self.plan.infos[ref[0]].variables[ref[1]].type, "out")
            if ref[1] not in wanted[kind][ref[0]]:
                wanted[kind][ref[0]].append(ref[1])
        self.outputs, self.discrete = wanted["out"], {k: wanted[k] for k in ("int", "bool")}
        self.inputs = {name: [] for name in self.plan.infos}
        for _, dst in s.connections:
            self.inputs[dst[0]].append(dst[1])
        for sig in s.signals:
            self.inputs[sig.target[0]].append(sig.target[1])
        self.index = {}  # (instance, variable) -> ("out" | "in" | "int" | "bool", slot)
        for name in self.plan.infos:
            for kind, names in (("out", self.outputs), ("int", wanted["int"]), ("bool", wanted["bool"]),
                                ("in", self.inputs)):
                self.index.update({(name, v): (kind, i) for i, v in enumerate(names[name])})

    def buffer(self, ref):
        """(ctypes array, slot) holding the current value of an instance's output or driven input."""
        kind, slot = self.index[ref]
        return self._ports_of[kind][ref[0]][1], slot

    def kind(self, ref) -> str:
        """Which buffer holds ref: "out" or "in" (Real), "int" (Integer, Enumeration) or "bool"."""
        return self.index[ref][0]

    def _discrete_gets(self, inst):
        """[(instance, call, protocol.PreparedRead)] of every Integer and Boolean read, in plan order."""
        gets = []
        for kind, call in (("int", "get_integers"), ("bool", "get_booleans")):
            for name in self.plan.order:
                port = self._ports_of[kind][name]
                if len(port[0]):
                    gets.append((inst[name], call, inst[name].prepared_read(call, port)))
        return gets

    def run(self):
        """Run to stop_time; returns self. Observers see every step; errors propagate after cleanup."""
        error = None
        start = wallclock.perf_counter()
        try:
            with self.system.started() as system:
                inst = system.instances
                self._out = {n: inst[n].real_port(self.outputs[n]) for n in inst}
                self._in = {n: inst[n].real_port(self.inputs[n]) for n in inst}
                self._ports_of = {"out": self._out, "in": self._in, **{
                    kind: {n: inst[n].discrete_port(names[n]) if names[n] else ((), ()) for n in inst}
                    for kind, names in self.discrete.items()}}
                units = self._units(inst)
                self.coupling = Coupling(self.schedule, units)
                self.gets = self._discrete_gets(inst)
                compiled = self._compiled(units)
                self.loop = "compiled" if compiled else "python"
                for n in inst:
                    inst[n].get_reals(self._out[n])
                for fmu, call, read in self.gets:
                    fmu.get_discrete(call, (read.args[1], read.args[3]))
                for o in self.observers:
                    o.post_init(self, self.grid.time(0))
                try:
                    if compiled:
                        run_blocks(self, self.coupling)
                    else:
                        self._run_steps(self.coupling.step_function())
                except StopRequested as stop:  # in step self.k of the Python loop
                    self.stop_requested(stop, self._show_step)
        except BaseException as exc:
            error = exc
            raise
        finally:
            self.wall_time = wallclock.perf_counter() - start
            for o in self.observers:
                o.post_terminate(self, error)
        return self

    def _compiled(self, units) -> bool:
        """Whether this run can use the compiled loop (see the module docstring)."""
        if self.wanted == "python":
            return False
        prepared = all(isinstance(u.fmu, FMIInstance) and u.fmu.compiled for u in units)
        blocks = all(supports_blocks(o) for o in self.observers)
        if self.wanted == "c":
            if not (prepared and blocks):
                raise BuildError("the compiled loop needs prepared co-simulation FMU instances (a Model Exchange "
                                 "unit runs in the Python loop) and observers with block hooks")
            return kernel.available()[0]
        return prepared and blocks and kernel.available()[0]

    def _run_steps(self, step):
        """The Python loop: one call of the step function and of every per-step hook per step."""
        pre, post = step_hooks(self)  # post: the Integer and Boolean reads first (fetch_discrete)
        n, h, t0 = self.grid.n, self.grid.h, self.grid.start
        for k in range(n - 1):
            self.k = k
            t = t0 + k * h
            for hook in pre:
                hook(self, k, t)
            step(t, h)
            t = t0 + (k + 1) * h  # grid.time(k + 1) for k + 1 < n
            for hook in post:
                hook(self, k + 1, t)
        self._last_step(step, pre, post)

    def at_step(self, k: int):
        """The loop is at step k (Execution.k: the step being run, n after the last)."""
        self.k = k

    def stop_requested(self, stop: StopRequested, show):
        """End the run in whose step k = self.k the FMU stop.instance asked to end the simulation
        (cosim/stops.py): after step k when the FMU did it and the rest of the step's schedule
        completes it for the system (finish_step; show() then shows step k to the observers, each loop
        its own way), else after step k - 1. Sets Execution.k and Execution.stopped."""
        k, grid = self.k, self.grid
        if stop.completed and finish_step(self.coupling, stop, grid.time(k), grid.step(k)):
            show()
            k += 1
        self.k = k
        self.stopped = {"instance": stop.instance, "time": grid.time(k), "step": k}

    def _show_step(self):
        """The Python loop's post-step hooks after step self.k, completed outside the step function."""
        k = self.k
        for hook in step_hooks(self)[1]:
            hook(self, k + 1, self.grid.time(k + 1))

    def _last_step(self, step, pre, post):
        """Step n - 1: it may be shorter (grid.step) and ends exactly at stop_time."""
        grid, k = self.grid, self.grid.n - 1
        self.k = k
        t = grid.time(k)
        for hook in pre:
            hook(self, k, t)
        step(t, grid.step(k))
        for hook in post:
            hook(self, k + 1, grid.time(k + 1))
        self.k = k + 1

    def fetch_discrete(self, ex, k, t):
        """The Integer and Boolean reads after step k - 1 (a post_step hook of the Python loop)."""
        for fmu, call, read in self.gets:
            status = read.function(*read.args)
            if status > 1:
                fmu.fail(call, status, self.grid.time(k - 1))

    def _units(self, inst):
        """The instances in stepping order as Unit records over the preallocated buffers, with the
        links of their SET_INPUTS in the schedule."""
        links = {op.unit: tuple(Link(*self.buffer(dst), *self.buffer(src)) for src, dst in op.links)
                 for op in self.schedule if op.code == SET_INPUTS}
        units = []
        for i, n in enumerate(self.plan.order):
            fmu, ports = inst[n], (self._in[n], self._out[n])
            calls = fmu.prepared(*ports) if isinstance(fmu, FMIInstance) else _method_calls(fmu, *ports)
            units.append(Unit(fmu, links[i], *calls))
        return units
