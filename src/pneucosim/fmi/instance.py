"""One FMI 2.0 co-simulation instance over fmpy's FMU2Slave: FMI2Instance, the FMI 2.0 side of the
instance protocol (fmi/protocol.py: the call order, the checks, the loops' prepared calls).

    inst = FMI2Instance(name, info)     # binaries/<platform>/
    inst.instantiate()                  # fmi2Instantiate(fmi2CoSimulation), logging on
    inst.set(variable, value) ...       # fmi2SetReal / fmi2SetInteger / fmi2SetBoolean
    inst.initialize(start_time, stop_time)   # fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2ExitInitializationMode
    inst.do_step(t_k, h) ...            # fmi2DoStep, with set_reals / get_reals (fmi2SetReal / fmi2GetReal) around it
    inst.terminate()
    inst.free()

FMI 2.0's way for an FMU to end the simulation (stop_request): fmi2DoStep returns fmi2Discard and
fmi2GetBooleanStatus(fmi2Terminated) then succeeds (ok or warning) with fmi2True. The request says
whether the FMU completed the step it discarded: fmi2GetRealStatus(fmi2LastSuccessfulTime) succeeds
with t + h (within the guard's step-time tolerance, reached); the master then completes the step for
the whole system and ends after it, else it ends after the step before (a failing inquiry: not
completed). Unless the FMU's last log message has status error or fatal: pythonfmu 0.7.0 answers
fmi2Terminated = true after every unsuccessful do_step, also one that failed, and pneucosim's FMUs fail
a step by logging the error and returning False (fmu_src/fmi_support.guarded), so such a discard stays
a failure; and unless a Ctrl-C landed in the FMU (then it is a KeyboardInterrupt, protocol._check).

Integer (and Enumeration) and Boolean outputs are both read into ints (fmi2Integer and fmi2Boolean are
int in FMI 2.0). prepared() and prepared_read give the loops new fmi2 function pointers without argtypes;
kernel.c calls the same fmi2DoStep pointer as the Python loop.
"""
from __future__ import annotations

import ctypes
import math
import sys

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from ..errors import StopRequested
from . import fmpy_adapter, pythonfmu_exit
from .fmpy_adapter import remove_extracted
from .model import ModelInfo
from .protocol import _SIGINTS, Calls, CompiledStep, FMIInstance, PreparedRead, no_call

__all__ = ["FMI2Instance", "FMUInstance", "reached", "remove_extracted", "_SIGINTS"]
DISCARD = 2
TERMINATED = 3  # fmi2Terminated, the fmi2StatusKind that fmi2GetBooleanStatus answers after a discard
LAST_SUCCESSFUL_TIME = 2  # fmi2LastSuccessfulTime, the fmi2StatusKind that fmi2GetRealStatus answers


def reached(last: float, t: float, h: float) -> bool:
    """Whether a step (t, h) ended at `last` (an fmi2LastSuccessfulTime): |last - (t + h)| within the
    tolerance of the guard's step check (fmu_src/c/guard.c): 1e-9 of the step and a few ulps of
    the times."""
    slack = 1e-9 * h + 16 * sys.float_info.epsilon * (abs(t + h) + abs(t))
    return math.isfinite(last) and abs(last - (t + h)) <= slack


class FMI2Instance(FMIInstance):
    """One instance of an FMI 2.0 co-simulation FMU; see the module docstring."""

    fmi_version = 2
    FUNCTIONS = {"set_reals": "fmi2SetReal", "do_step": "fmi2DoStep", "get_reals": "fmi2GetReal",
                 "get_integers": "fmi2GetInteger", "get_booleans": "fmi2GetBoolean",
                 "instantiate": "fmi2Instantiate", "enter_initialization": "fmi2EnterInitializationMode",
                 "exit_initialization": "fmi2ExitInitializationMode", "get_state": "fmi2GetFMUstate",
                 "set_state": "fmi2SetFMUstate", "free_state": "fmi2FreeFMUstate", "terminate": "fmi2Terminate",
                 "free": "fmi2FreeInstance"}
    FMPY_CLASS = FMU2Slave  # fmpy's class of the interface (fmi/exchange.py: its Model Exchange one)
    MORE_FUNCTIONS = ("fmi2SetupExperiment", "fmi2SetInteger", "fmi2SetBoolean", "fmi2GetBooleanStatus",
                      "fmi2GetRealStatus")  # the other FMI functions it calls

    def __init__(self, name: str, info: ModelInfo):
        self._fmu = fmpy_adapter.open_slave(self.FMPY_CLASS, name, info)
        pythonfmu_exit.keep(fmpy_adapter.library(self._fmu))
        super().__init__(name, info, fmpy_adapter.typed_functions(self._fmu))
        f = self._typed_functions
        self._do_step, self._set_real, self._get_real = f.get("fmi2DoStep"), f["fmi2SetReal"], f["fmi2GetReal"]
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger2)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _logger2(self, env, instance, status, category, message):
        self._logger(status, message)

    def _new_component(self):
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        return self._fmu.component

    def enter_initialization(self, start_time: float, stop_time: float):
        self._check("fmi2SetupExperiment", self._typed_functions["fmi2SetupExperiment"](
            self.component, 0, 0.0, start_time, 1, stop_time))
        self._call("enter_initialization")

    def set(self, name: str, value):
        var = self.info.variables[name]
        ctype = ctypes.c_double if var.type == "Real" else ctypes.c_int  # fmi2Integer and fmi2Boolean are int
        function = f"fmi2Set{var.type}"
        self._check(function, self._typed_functions[function](self.component, (ctypes.c_uint * 1)(var.vr), 1,
                                                        (ctype * 1)(value)))

    def set_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi2SetReal", self._set_real(self.component, vrs, len(vrs), values))

    def get_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi2GetReal", self._get_real(self.component, vrs, len(vrs), values))

    def prepared_read(self, call: str, port) -> PreparedRead:
        vrs, values = port
        f = fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS[call])
        return PreparedRead(f, (ctypes.c_void_p(self.component), vrs, ctypes.c_size_t(len(vrs)), values), f)

    def do_step(self, t: float, h: float):
        status = self._do_step(self.component, t, h, 1)
        if status > 1:
            self.fail("do_step", status, t, h)
        self.time = t

    def prepared(self, port_in, port_out) -> Calls:
        component = ctypes.c_void_p(self.component)

        def port(call, vrs, values):
            if not len(vrs):
                return no_call, ()
            return fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS[call]), \
                (component, vrs, ctypes.c_size_t(len(vrs)), values)
        set_real, set_args = port("set_reals", *port_in)
        get_real, get_args = port("get_reals", *port_out)
        return Calls(set_real, set_args, fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS["do_step"]), component,
                     get_real, get_args)

    def compiled_step(self) -> CompiledStep:
        return CompiledStep(fmpy_adapter.raw_function(self._fmu, "fmi2DoStep"), None)

    def stop_request(self, status: int, t: float, h: float | None) -> StopRequested | None:
        """A discard (not after a Ctrl-C) for which asks_to_stop holds; completed: completed_step."""
        if status != DISCARD or self._interrupted() or not self.asks_to_stop():
            return None
        return StopRequested(self.name, t, h is not None and self.completed_step(t, h))

    def _inquire(self, function: str, kind: int, value) -> int:
        """The status of one fmi2Get*Status(kind) into the ctypes value. Whatever the inquiry logs is
        dropped, so that a failure keeps the FMU's own message about the step."""
        kept, kept_status = list(self.log), self.log_status
        try:
            return self._typed_functions[function](self.component, kind, ctypes.byref(value))
        finally:
            self.log.clear()
            self.log.extend(kept)
            self.log_status = kept_status

    def asks_to_stop(self) -> bool:
        """After fmi2DoStep returned fmi2Discard: True if the FMU's last log message is not an error
        (status error or fatal, see the module docstring) and fmi2GetBooleanStatus(fmi2Terminated)
        succeeds (ok or warning) with fmi2True (the inquiry's own log is dropped: _inquire)."""
        if self.log and self.log_status >= 3:
            return False
        value = ctypes.c_int(0)  # fmi2Boolean
        return self._inquire("fmi2GetBooleanStatus", TERMINATED, value) <= 1 and bool(value.value)

    def completed_step(self, t: float, h: float) -> bool:
        """After a discard that asks to stop: True if fmi2GetRealStatus(fmi2LastSuccessfulTime)
        succeeds (ok or warning) with t + h (reached): the FMU did the whole step before it asked."""
        value = ctypes.c_double(math.nan)  # fmi2Real
        return self._inquire("fmi2GetRealStatus", LAST_SUCCESSFUL_TIME, value) <= 1 and reached(value.value, t, h)


FMUInstance = FMI2Instance  # the former name
