"""One FMI 2.0 co-simulation instance over fmpy: value references, batched get/set, lifecycle.

Lifecycle, in this order (FMI 2.0 co-simulation state machine):

    inst = FMUInstance(name, info)      # loads the binary (extracted once per process)
    inst.instantiate()
    inst.set(variable, value) ...       # parameters and start values
    inst.initialize(start_time, stop_time)   # setupExperiment, enter and exit initialization mode
    inst.do_step(t_k, h) ...            # with set_reals / get_reals around each step
    inst.terminate()
    inst.free()                         # always, also after an error (see System.started)

Every FMI call is checked in one place (_check): a status of discard, error or fatal raises FMUError
naming the instance, the function, the simulation time and the FMU's last log message. The one
exception is FMI 2.0's way for an FMU to end the simulation: fmi2DoStep returns fmi2Discard and
fmi2GetBooleanStatus(fmi2Terminated) then succeeds (ok or warning) with fmi2True; that raises
StopRequested, which the master turns into a clean end (asks_to_stop). The request says whether the
FMU completed the step it discarded: fmi2GetRealStatus(fmi2LastSuccessfulTime) succeeds with t + h
(within the guard's step-time tolerance, reached); the master then completes the step for the whole
system and ends after it, else it ends after the step before (a failing inquiry: not completed).
Unless the FMU's last log message has status error or fatal: pythonfmu 0.7.0 answers fmi2Terminated
= true after every unsuccessful do_step, also one that failed, and pneucosim's FMUs fail a step by
logging the error and returning False (fmu_src/fmi_support.guarded), so such a discard stays a failure. A KeyboardInterrupt
that arrived while the FMU's Python code ran (same interpreter: Ctrl-C) comes back as a failed status
(its log says "KeyboardInterrupt()" or only "unknown error"); _check raises KeyboardInterrupt when a
SIGINT arrived since the instance was made (counted by _note_sigint, installed over Python's default
handler) or the log names it.

The master's loop does not go through set_reals/do_step/get_reals: prepared(port_in, port_out) gives it
the three fmi2 function pointers with their argument tuples prepared once (fmi2SetReal and
fmi2GetReal take only constant arguments: the component, the value-reference array, its length, the
value buffer). These pointers are separate ctypes objects without argtypes, so ctypes converts
nothing per call; measured on this machine 1.2-1.3 µs per call instead of 1.8 (fmpy's pointers with
argtypes) and 2.0 (set_reals). The loop checks the returned status itself and calls fail() on error.
"""
from __future__ import annotations

import atexit
import ctypes
import gc
import math
import shutil
import signal
import sys
import tempfile
import threading
from collections import deque
from typing import NamedTuple

from fmpy import calloc, extract, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference)

from ..errors import FMUDivergenceError, FMUError, StopRequested
from . import pythonfmu_exit
from .model import ModelInfo

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
DISCARD = 2
TERMINATED = 3  # fmi2Terminated, the fmi2StatusKind that fmi2GetBooleanStatus answers after a discard
LAST_SUCCESSFUL_TIME = 2  # fmi2LastSuccessfulTime, the fmi2StatusKind that fmi2GetRealStatus answers


def reached(last: float, t: float, h: float) -> bool:
    """Whether a step (t, h) ended at `last` (an fmi2LastSuccessfulTime): |last - (t + h)| within the
    tolerance of the guard's step check (fmu_src/c/guard.c): 1e-9 of the step and a few ulps of
    the times."""
    slack = 1e-9 * h + 16 * sys.float_info.epsilon * (abs(t + h) + abs(t))
    return math.isfinite(last) and abs(last - (t + h)) <= slack


_EXTRACTED: dict = {}
_SIGINTS = [0]  # SIGINTs received since the process started (_note_sigint)


def _note_sigint(signum, frame):
    """Python's own SIGINT handler that also counts: a KeyboardInterrupt raised inside an FMU's Python
    code comes back as a failed status whose log may say only "unknown error" (pythonfmu's setReal)."""
    _SIGINTS[0] += 1
    signal.default_int_handler(signum, frame)


def _watch_sigint():
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _note_sigint)


def _unzipped(info: ModelInfo) -> str:
    """Extract each FMU once per process; removed at exit."""
    stat = info.path.stat()
    key = (str(info.path), stat.st_size, stat.st_mtime_ns)
    if key not in _EXTRACTED:
        _EXTRACTED[key] = extract(str(info.path), tempfile.mkdtemp(prefix="pneucosim-fmu-"))
    return _EXTRACTED[key]


@atexit.register
def remove_extracted():
    """Remove this process's extracted FMUs (at exit; pool workers call it before leaving at once)."""
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)


class Calls(NamedTuple):
    """The prepared hot-loop calls of one instance; each returns the fmi2Status as an int.

        set_real(*set_args)                       fmi2SetReal of the input port
        do_step(component, c_double(t), c_double(h), 1)   fmi2DoStep
        get_real(*get_args)                       fmi2GetReal of the output port
    """

    set_real: object
    set_args: tuple
    do_step: object
    component: object
    get_real: object
    get_args: tuple


def _no_call(*args):
    return 0


class FMUInstance:
    """One instance of an FMU; see the module docstring for the call order."""

    def __init__(self, name: str, info: ModelInfo):
        self.name, self.info = name, info
        self.time = 0.0
        self.log = deque(maxlen=20)
        self.log_status = 0  # the fmi2Status of the last log message
        self._fmu = FMU2Slave(guid=info.guid, unzipDirectory=_unzipped(info),
                              modelIdentifier=info.model_identifier, instanceName=name)
        pythonfmu_exit.keep(self._fmu.dll)
        self._fns = f = self._fmu._functions
        self._do_step, self._set_real, self._get_real = f["fmi2DoStep"], f["fmi2SetReal"], f["fmi2GetReal"]
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.component = None
        self._sigints = _SIGINTS[0]
        _watch_sigint()

    def _logger(self, env, instance, status, category, message):
        text = (message or b"").decode("utf-8", "replace").strip()
        self.log.append(text.splitlines()[-1] if text else text)
        self.log_status = status

    def _interrupted(self) -> bool:
        return _SIGINTS[0] > self._sigints or any("KeyboardInterrupt" in line for line in self.log)

    def _check(self, function, status):
        if status > 1:
            label = STATUS[status] if status < len(STATUS) else status
            if self._interrupted():
                self._sigints = _SIGINTS[0]
                gc.disable()  # the interrupted FMU's objects can crash the cycle collector (docs/reliability.md)
                raise KeyboardInterrupt  # Ctrl-C landed in the FMU's Python code (see _note_sigint)
            diverged = bool(self.log) and "diverged" in self.log[-1]
            raise (FMUDivergenceError if diverged else FMUError)(self.name, function, self.time, label, self.log)

    def _call(self, function, *args):
        self._check(function, self._fns[function](self.component, *args))

    def instantiate(self):
        try:
            self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:
            raise FMUError(self.name, "fmi2Instantiate", self.time, "null instance", self.log) from None
        self.component = self._fmu.component

    def initialize(self, start_time: float, stop_time: float):
        self.time = start_time
        self._call("fmi2SetupExperiment", 0, 0.0, start_time, 1, stop_time)
        self._call("fmi2EnterInitializationMode")
        self._call("fmi2ExitInitializationMode")

    def set(self, name: str, value):
        """Set one variable by name, converted to its FMI type."""
        var = self.info.variables[name]
        ctype = ctypes.c_double if var.type == "Real" else ctypes.c_int
        self._call(f"fmi2Set{var.type}", (fmi2ValueReference * 1)(var.vr), 1, (ctype * 1)(value))

    def real_port(self, names):
        """(value references, value buffer) ctypes arrays for batched Real access to `names`."""
        vrs = (fmi2ValueReference * len(names))(*(self.info.variables[n].vr for n in names))
        return vrs, (fmi2Real * len(names))()

    def set_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi2SetReal", self._set_real(self.component, vrs, len(vrs), values))

    def get_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi2GetReal", self._get_real(self.component, vrs, len(vrs), values))

    def discrete_port(self, names):
        """(value references, int buffer) ctypes arrays for batched Integer (and Enumeration) or Boolean
        access to `names` (fmi2Integer and fmi2Boolean are both int in FMI 2.0)."""
        vrs = (fmi2ValueReference * len(names))(*(self.info.variables[n].vr for n in names))
        return vrs, (ctypes.c_int * len(names))()

    def get_discrete(self, function: str, port):
        """fmi2GetInteger or fmi2GetBoolean (function) of a discrete_port, checked."""
        vrs, values = port
        if len(vrs):
            self._check(function, self._fns[function](self.component, vrs, len(vrs), values))

    def prepared_get(self, function: str, port):
        """(pointer, argument tuple) of fmi2GetInteger or fmi2GetBoolean over a discrete_port, for the loops."""
        vrs, values = port
        f = self._fmu.dll[function]  # a new pointer object without argtypes, as prepared()'s
        f.restype = ctypes.c_int
        return f, (ctypes.c_void_p(self.component), vrs, ctypes.c_size_t(len(vrs)), values)

    def do_step(self, t: float, h: float):
        status = self._do_step(self.component, t, h, 1)
        if status > 1:
            self.fail("fmi2DoStep", status, t, h)
        self.time = t

    def prepared(self, port_in, port_out) -> Calls:
        """The hot-loop calls over two ports of real_port (see the module docstring)."""
        def raw(function):  # a new pointer object: fmpy's own keep their argtypes
            f = self._fmu.dll[function]
            f.restype = ctypes.c_int
            return f
        component = ctypes.c_void_p(self.component)

        def port(function, vrs, values):
            if not len(vrs):
                return _no_call, ()
            return raw(function), (component, vrs, ctypes.c_size_t(len(vrs)), values)
        set_real, set_args = port("fmi2SetReal", *port_in)
        get_real, get_args = port("fmi2GetReal", *port_out)
        return Calls(set_real, set_args, raw("fmi2DoStep"), component, get_real, get_args)

    def fail(self, function: str, status: int, t: float, h: float | None = None):
        """Raise the error of a failed hot-loop call (status > 1) made at simulation time t, or
        StopRequested when the call was an fmi2DoStep whose discard means the FMU asks to stop; h, the
        step's size, says whether it completed the step (completed_step; not without h)."""
        self.time = t
        if function == "fmi2DoStep" and status == DISCARD and not self._interrupted() and self.asks_to_stop():
            raise StopRequested(self.name, t, h is not None and self.completed_step(t, h))
        self._check(function, status)

    def _inquire(self, function: str, kind: int, value) -> int:
        """The status of one fmi2Get*Status(kind) into the ctypes value. Whatever the inquiry logs is
        dropped, so that a failure keeps the FMU's own message about the step."""
        kept, kept_status = list(self.log), self.log_status
        try:
            return self._fns[function](self.component, kind, ctypes.byref(value))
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

    def terminate(self):
        self._call("fmi2Terminate")

    def free(self):
        """Free the instance. The shared library stays loaded: unloading an embedded Python is unsafe."""
        if self.component is not None:
            self._fns["fmi2FreeInstance"](self.component)
            self.component = None
