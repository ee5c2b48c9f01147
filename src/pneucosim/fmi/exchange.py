"""A Model Exchange FMU as a unit of the co-simulation: FMI2Exchange and FMI3Exchange, the FMI 2.0 and
3.0 instance classes (fmi/instance.py, fmi/instance3.py) over fmpy's FMU2Model and FMU3Model, the
master integrating the FMU between communication points. A plan hosts an FMU so when the scenario says
`interface: model-exchange` (or the FMU has no co-simulation interface); see docs/model-exchange.md.

    inst.instantiate()                      # fmi2Instantiate(fmi2ModelExchange) / fmi3InstantiateModelExchange
    inst.set(...); inst.initialize(t0, t1)  # as in co-simulation, then the event iteration and
                                            # continuous-time mode; the solver starts at t0
    inst.do_step(t, h)                      # integrate from t to t + h (below)

A step from t: inputs or parameters changed since the last step (the master holds them constant over a
step, so they jump at t) make an event at t: Event Mode, the event iteration, continuous-time mode, and
the solver restarts. Then the solver integrates to the first of t + h and the FMU's next time event (and,
for euler, the next internal step): SUNDIALS CVODE through fmpy (fmpy.sundials.CVodeSolver: BDF with a
dense linear solver, root finding on the event indicators) or fmpy's ForwardEuler. After each solver step
comes fmi*CompletedIntegratorStep when the FMU needs it; a state event (a root of an indicator), a time
event or a step event runs the event iteration and restarts the solver. An FMU that asks to terminate
(in an event iteration or a completed step) ends the run as a co-simulation FMU does: StopRequested,
completed when it asked at t + h. The outputs after do_step(t, h) are the FMU's at t + h.

The solver's callbacks (states, derivatives, indicators, time) call the FMU's functions and never raise
(an exception in a ctypes callback is only printed): a failing status is kept, the values become NaN,
and the step raises the FMU's error (FMUError naming the FMI function and the FMU's last log message); a
solver failure without one raises FMUError naming CVode and its message.

events: the events handled so far by kind (state, time, step, input), which the manifest records.
"""
from __future__ import annotations

import ctypes
import math

from fmpy.fmi2 import FMU2Model, fmi2EventInfo
from fmpy.fmi3 import FMU3Model
from fmpy.simulation import ForwardEuler
from fmpy.sundials import CVodeSolver

from ..errors import FMUError, StopRequested
from .instance import FMI2Instance
from .instance3 import FMI3Instance
from .protocol import Calls, CompiledStep

__all__ = ["FMI2Exchange", "FMI3Exchange", "EVENT_KINDS"]
EVENT_KINDS = ("state", "time", "step", "input")
NAN = float("nan")
MAX_STUCK = 100  # solver steps in a row that end where they began: the events accumulate (a Zeno point)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300)


class _Held:
    """The solver's input object: the master sets the inputs at the communication points and holds them
    over the step, so there is nothing to apply in between."""

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        pass


class _Exchange:
    """The Model Exchange half of FMI2Exchange and FMI3Exchange: the version's ME functions in ME, its
    event update in _update."""

    interface = "model-exchange"
    compiled = False
    ME: dict  # neutral name -> the version's FMI function

    def _setup_exchange(self):
        me = self.info.exchange
        self.nx, self.nz, self.completed_step = me.states, me.event_indicators, me.completed_step
        self.events = dict.fromkeys(EVENT_KINDS, 0)
        self._solver = None
        self._failure = None  # (FMI function, status) of the first failed call in a solver callback
        self._held = b""      # the inputs of the last step, as bytes (a change is an input event)
        self._changed = False  # a parameter was set since the last step
        self._next_event = math.inf

    # --- the solver's callbacks: never raise (see the module docstring)
    def _callback(self, operation, fill):
        function, component = self._typed_functions[self.ME[operation]], self.component

        def call(pointer, n):
            status = function(component, pointer, n)
            if self._kept(operation, status):
                for i in range(n if fill else 0):
                    pointer[i] = NAN
            return status
        return call

    def _kept(self, operation: str, status: int) -> bool:
        """Whether a callback's status failed; the first failure is kept for _raise_failure."""
        if status > 1:
            self._failure = self._failure or (self.ME[operation], status)
        return status > 1

    def _set_time(self, t):
        self._kept("set_time", self._typed_functions[self.ME["set_time"]](self.component, t))

    def _new_solver(self, t: float):
        s = self.info.solver
        args = dict(nx=self.nx, nz=self.nz, get_x=self._callback("get_states", True),
                    set_x=self._callback("set_states", False), get_dx=self._callback("derivatives", True),
                    get_z=self._callback("indicators", True), input=_Held())
        if s.method == "euler":
            return ForwardEuler(**args)
        return CVodeSolver(get_nominals=self._callback("nominals", True), set_time=self._set_time, startTime=t,
                           maxStep=s.max_step or math.inf, relativeTolerance=s.relative_tolerance, **args)

    def _raise_failure(self, t: float, solver_error: Exception | None = None):
        self.time = t
        if self._failure is not None:
            function, status = self._failure
            self._failure = None
            self._check(function, status)
        if solver_error is not None:
            raise FMUError(self.name, "CVode", t, "error", [str(solver_error)]) from None

    def _call(self, operation: str, *args):
        """An operation of the protocol or of ME (enter_event, enter_continuous), checked."""
        if operation in self.ME:
            return self._check(self.ME[operation], self._typed_functions[self.ME[operation]](self.component, *args))
        return super()._call(operation, *args)

    def _restart(self, t: float):
        """The solver starts again at t from the FMU's states: CVode is re-initialised; forward Euler, whose
        only memory is the event indicators of its last step, is made anew and so reads them after the
        event (fmpy's ForwardEuler.reset keeps the ones from before it, and a sign change the event
        itself made, as a bounce's h from below 0 to 0, would be a second state event at its next step)."""
        if isinstance(self._solver, CVodeSolver):
            self._solver.reset(t)
        else:
            self._solver = self._new_solver(t)
        self._raise_failure(t)

    # --- the lifecycle
    def initialize(self, start_time: float, stop_time: float):
        self._setup_exchange()
        super().initialize(start_time, stop_time)
        self._iterate(start_time, entered=True)
        self._solver = self._new_solver(start_time)
        self._raise_failure(start_time)

    def _iterate(self, t: float, entered: bool = False, step_start: float | None = None):
        """The event iteration at t (Event Mode entered unless `entered`), then continuous-time mode.
        step_start: the step's start, for a request to terminate (None: at initialisation)."""
        if not entered:
            self._call("enter_event")
        needed = True
        while needed:
            needed, terminate, defined, next_time = self._update()
            if terminate and step_start is None:
                raise FMUError(self.name, self.ME["enter_continuous"], t, "refused",
                               ["the FMU asked to terminate in its initial event iteration"])
            if terminate:
                raise StopRequested(self.name, step_start, _close(t, self._end))
        self._next_event = next_time if defined else math.inf
        self._call("enter_continuous")

    def set(self, name: str, value):
        super().set(name, value)
        self._changed = True

    def set_state(self, state):
        super().set_state(state)
        self._changed = True  # the solver restarts from the restored states at the next step

    def set_reals(self, port):
        super().set_reals(port)
        self._changed = True

    def do_step(self, t: float, h: float):
        self.time, self._end = t, t + h
        if self._changed:
            self._changed = False
            self.events["input"] += 1
            self._iterate(t, step_start=t)
            self._restart(t)
        now, end, euler = t, t + h, self.info.solver.method == "euler"
        internal, stuck = self.info.solver.max_step or h, 0
        while now < end and not _close(now, end):
            target = min(end, self._next_event, now + internal if euler else math.inf)
            try:
                state_event, _, reached = self._solver.step(now, target)
            except RuntimeError as error:  # CVode's failure (fmpy raises RuntimeError)
                self._raise_failure(now, error)
            stuck = stuck + 1 if reached <= now else 0
            if stuck > MAX_STUCK:
                raise FMUError(self.name, "CVode", now, "error", [f"{MAX_STUCK} events at t={now:.9g} without "
                                                                  f"time advancing (the FMU's events accumulate)"])
            now = reached
            self._set_time(now)  # the solver leaves the FMU at its last evaluation's time
            self._raise_failure(now)
            self._after_solver_step(t, now, state_event)

    def _after_solver_step(self, t: float, now: float, state_event: bool):
        step_event = False
        if self.completed_step:
            step_event, terminate = self._completed()
            if terminate:
                raise StopRequested(self.name, t, _close(now, self._end))
        time_event = _close(now, self._next_event)
        if state_event or time_event or step_event:
            for kind, happened in zip(EVENT_KINDS, (state_event, time_event, step_event)):
                self.events[kind] += bool(happened)
            self._iterate(now, step_start=t)
            self._restart(now)

    def prepared(self, port_in, port_out) -> Calls:
        """The Python loop's calls: set and get as in co-simulation (fmi*SetReal in continuous-time mode);
        the step is do_step, after a comparison of the held inputs with the last step's."""
        base = super().prepared(port_in, port_out)
        values = port_in[1]
        if len(values):  # the inputs as the FMU holds them now: the first step's may differ
            now = (type(values))()
            self.get_reals((port_in[0], now))
            self._held = bytes(now)

        def step(component, t, h, flag):
            held = bytes(values)
            if held != self._held:
                self._held, self._changed = held, True
            self.do_step(t.value, h.value)
            return 0
        return base._replace(do_step=step)

    def compiled_step(self) -> CompiledStep:
        raise TypeError(f"{self.name}: a Model Exchange unit has no compiled step (it runs in the Python loop)")


class FMI2Exchange(_Exchange, FMI2Instance):
    """An FMI 2.0 Model Exchange FMU as a unit; see the module docstring."""

    FMPY_CLASS = FMU2Model
    FUNCTIONS = {**FMI2Instance.FUNCTIONS, "do_step": "fmi2SetContinuousStates"}
    ME = {"set_time": "fmi2SetTime", "get_states": "fmi2GetContinuousStates", "set_states": "fmi2SetContinuousStates",
          "derivatives": "fmi2GetDerivatives", "indicators": "fmi2GetEventIndicators",
          "nominals": "fmi2GetNominalsOfContinuousStates", "enter_event": "fmi2EnterEventMode",
          "enter_continuous": "fmi2EnterContinuousTimeMode"}

    def _update(self):
        info = fmi2EventInfo()
        self._check("fmi2NewDiscreteStates", self._typed_functions["fmi2NewDiscreteStates"](
            self.component, ctypes.byref(info)))
        return (bool(info.newDiscreteStatesNeeded), bool(info.terminateSimulation),
                bool(info.nextEventTimeDefined), info.nextEventTime)

    def _completed(self):
        enter, terminate = ctypes.c_int(0), ctypes.c_int(0)
        self._check("fmi2CompletedIntegratorStep", self._typed_functions["fmi2CompletedIntegratorStep"](
            self.component, 1, ctypes.byref(enter), ctypes.byref(terminate)))
        return bool(enter.value), bool(terminate.value)


class FMI3Exchange(_Exchange, FMI3Instance):
    """An FMI 3.0 Model Exchange FMU as a unit; see the module docstring."""

    FMPY_CLASS = FMU3Model
    FUNCTIONS = {**FMI3Instance.FUNCTIONS, "do_step": "fmi3SetContinuousStates",
                 "instantiate": "fmi3InstantiateModelExchange"}
    ME = {"set_time": "fmi3SetTime", "get_states": "fmi3GetContinuousStates", "set_states": "fmi3SetContinuousStates",
          "derivatives": "fmi3GetContinuousStateDerivatives", "indicators": "fmi3GetEventIndicators",
          "nominals": "fmi3GetNominalsOfContinuousStates", "enter_event": "fmi3EnterEventMode",
          "enter_continuous": "fmi3EnterContinuousTimeMode"}

    def _update(self):
        flags = [ctypes.c_bool(False) for _ in range(5)]
        next_time = ctypes.c_double(math.inf)
        needed, terminate, _, _, defined = flags
        self._check("fmi3UpdateDiscreteStates", self._typed_functions["fmi3UpdateDiscreteStates"](
            self.component, *(ctypes.byref(f) for f in flags), ctypes.byref(next_time)))
        return needed.value, terminate.value, defined.value, next_time.value

    def _completed(self):
        enter, terminate = ctypes.c_bool(False), ctypes.c_bool(False)
        self._check("fmi3CompletedIntegratorStep", self._typed_functions["fmi3CompletedIntegratorStep"](
            self.component, True, ctypes.byref(enter), ctypes.byref(terminate)))
        return enter.value, terminate.value
