"""One co-simulation FMU instance, whatever its FMI version: FMIInstance, the abstract base class of
FMI2Instance (fmi/instance.py) and FMI3Instance (fmi/instance3.py). The system and the master
(cosim/system.py, cosim/) drive every instance through these operations alone; each version maps them
to its own FMI functions (its FUNCTIONS table) and says what it is in its fmi_version.

Lifecycle, in this order (the co-simulation state machine of both versions):

    inst = FMI2Instance(name, info)     # or FMI3Instance; loads the binary (extracted once per process)
    inst.instantiate()
    inst.set(variable, value) ...       # parameters and start values
    inst.initialize(start_time, stop_time)   # enter_initialization, exit_initialization
    inst.do_step(t_k, h) ...            # with set_reals / get_reals (get_integers, get_booleans) around each step
    inst.terminate()
    inst.free()                         # always, also after an error (see System.started)

get_state, set_state and free_state save and restore the FMU's state (for FMUs whose model description
says canGetAndSetFMUstate).

Every call is checked in one place (_check): a status of discard, error or fatal raises FMUError naming
the instance, the FMI function, the simulation time and the FMU's last log message. A KeyboardInterrupt
that arrived while the FMU's Python code ran (same interpreter: Ctrl-C) comes back as a failed status
(its log says "KeyboardInterrupt()" or only "unknown error"); _check raises KeyboardInterrupt when a
SIGINT arrived since the instance was made (counted by _note_sigint, installed over Python's default
handler) or the log names it.

An FMU asks to end the simulation the same way for the master in both versions: its step raises
StopRequested(instance, t, completed) from fail("do_step", ...), which the master turns into a clean
end (cosim/stops.py). What counts as a request is the version's (stop_request): FMI 2.0's fmi2DoStep
returns fmi2Discard and fmi2GetBooleanStatus(fmi2Terminated) says true; FMI 3.0's fmi3DoStep succeeds
with terminateSimulation = true. completed: the FMU did the whole step before it asked.

The master's loops do not go through set_reals/do_step/get_reals. prepared(port_in, port_out) gives
them the step's three calls with their argument tuples prepared once (Calls; the Integer and Boolean
reads: prepared_read, PreparedRead); the Python loop calls them and sends a status above warning to
fail(call, status, t, h), call one of LOOP_CALLS. The set and get calls are function pointers without
argtypes, so ctypes converts nothing per call: measured on this machine 1.2-1.3 µs per call instead of
1.8 (fmpy's pointers with argtypes) and 2.0 (set_reals). The compiled loop (cosim/kernel.c) calls the
same pointers with the same buffers, and for the step the pointer of compiled_step(); it reads the
calling convention from fmi_version and reports the failed call by its index in LOOP_CALLS.
"""
from __future__ import annotations

import abc
import ctypes
import gc
import signal
import threading
from collections import deque
from typing import ClassVar, NamedTuple

from ..errors import FMUDivergenceError, FMUError, StopRequested
from .model import ModelInfo

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
LOOP_CALLS = ("set_reals", "do_step", "get_reals", "get_integers", "get_booleans")  # kernel.c's call indices
OPERATIONS = LOOP_CALLS + ("instantiate", "enter_initialization", "exit_initialization", "get_state",
                           "set_state", "free_state", "terminate", "free")  # the keys of every FUNCTIONS table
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


class Calls(NamedTuple):
    """The prepared calls of one instance's step; each returns the status as an int.

        set_real(*set_args)                                set_reals of the input port
        do_step(component, c_double(t), c_double(h), 1)   do_step (this signature in both versions)
        get_real(*get_args)                                get_reals of the output port
    """

    set_real: object
    set_args: tuple
    do_step: object
    component: object
    get_real: object
    get_args: tuple


class PreparedRead(NamedTuple):
    """The prepared get_integers or get_booleans of one discrete_port.

    function(*args) is the Python loop's call (returns the status); args begin (component, value
    references, their number, the int buffer). raw is the function pointer kernel.c calls with them;
    flags, when not None, the one-byte buffer it reads FMI 3.0 Booleans into before copying them into
    the ints (function does the same)."""

    function: object
    args: tuple
    raw: object
    flags: object = None


class CompiledStep(NamedTuple):
    """What kernel.c calls for an instance's step: the do-step function pointer and, for FMI 3.0, the
    address of the instance's DoStepOutputs, where fmi3DoStep writes its output arguments (None for
    FMI 2.0)."""

    do_step: object
    outputs: int | None


def no_call(*args):
    """The prepared call of an empty port: nothing to set or get."""
    return 0


class FMIInstance(abc.ABC):
    """One instance of an FMU; see the module docstring for the call order and the rules."""

    fmi_version: ClassVar[int]  # 2 or 3: the FMI version, and the calling convention kernel.c uses
    interface: ClassVar[str] = "co-simulation"  # or "model-exchange" (fmi/exchange.py)
    compiled: ClassVar[bool] = True  # whether kernel.c can step it (a Model Exchange unit steps in Python)
    FUNCTIONS: ClassVar[dict]   # every operation (OPERATIONS) -> the FMI function that does it

    def __init__(self, name: str, info: ModelInfo, functions: dict):
        """functions: FMI function name -> a ctypes function with argtypes (fmpy_adapter.typed_functions)."""
        self.name, self.info = name, info
        self.time = 0.0
        self.log = deque(maxlen=20)
        self.log_status = 0  # the status of the last log message
        self.component = None
        self._typed_functions = functions
        self._sigints = _SIGINTS[0]
        _watch_sigint()

    def _logger(self, status, message):
        text = (message or b"").decode("utf-8", "replace").strip()
        self.log.append(text.splitlines()[-1] if text else text)
        self.log_status = status

    def _interrupted(self) -> bool:
        return _SIGINTS[0] > self._sigints or any("KeyboardInterrupt" in line for line in self.log)

    def _check(self, function: str, status: int):
        """Raise the error of the FMI function's status, if it is above warning (see the module docstring)."""
        if status > 1:
            label = STATUS[status] if status < len(STATUS) else status
            if self._interrupted():
                self._sigints = _SIGINTS[0]
                gc.disable()  # the interrupted FMU's objects can crash the cycle collector (docs/reliability.md)
                raise KeyboardInterrupt  # Ctrl-C landed in the FMU's Python code (see _note_sigint)
            diverged = bool(self.log) and "diverged" in self.log[-1]
            raise (FMUDivergenceError if diverged else FMUError)(self.name, function, self.time, label, self.log)

    def _call(self, operation: str, *args):
        """The operation's FMI function on this instance, checked."""
        function = self.FUNCTIONS[operation]
        self._check(function, self._typed_functions[function](self.component, *args))

    def instantiate(self):
        """Instantiate the FMU for co-simulation, its log messages kept in self.log."""
        try:
            self.component = self._new_component()
        except Exception:
            raise FMUError(self.name, self.FUNCTIONS["instantiate"], self.time, "null instance", self.log) from None

    @abc.abstractmethod
    def _new_component(self):
        """The version's instantiate through fmpy (which raises when the FMU gives no instance)."""

    @abc.abstractmethod
    def enter_initialization(self, start_time: float, stop_time: float):
        """Enter initialization mode for an experiment from start_time to stop_time."""

    def exit_initialization(self):
        self._call("exit_initialization")

    def initialize(self, start_time: float, stop_time: float):
        """enter_initialization, then exit_initialization: the instance is ready to step."""
        self.time = start_time
        self.enter_initialization(start_time, stop_time)
        self.exit_initialization()

    @abc.abstractmethod
    def set(self, name: str, value):
        """Set one variable by name, converted to its FMI type."""

    def real_port(self, names):
        """(value references, value buffer) ctypes arrays for batched Real access to `names`."""
        vrs = (ctypes.c_uint32 * len(names))(*(self.info.variables[n].vr for n in names))
        return vrs, (ctypes.c_double * len(names))()

    def discrete_port(self, names):
        """(value references, int buffer) ctypes arrays for batched Integer (and Enumeration) or Boolean
        access to `names`; each version reads into the ints (prepared_read)."""
        vrs = (ctypes.c_uint32 * len(names))(*(self.info.variables[n].vr for n in names))
        return vrs, (ctypes.c_int * len(names))()

    @abc.abstractmethod
    def set_reals(self, port):
        """Set the values of a real_port's buffer, checked."""

    @abc.abstractmethod
    def get_reals(self, port):
        """Read a real_port's values into its buffer, checked."""

    def get_integers(self, port):
        """Read a discrete_port of Integer (and Enumeration) variables, checked."""
        self.get_discrete("get_integers", port)

    def get_booleans(self, port):
        """Read a discrete_port of Boolean variables (as 0 and 1), checked."""
        self.get_discrete("get_booleans", port)

    def get_discrete(self, call: str, port):
        """get_integers or get_booleans (call) of a discrete_port, checked."""
        if len(port[0]):
            read = self.prepared_read(call, port)
            self._check(self.FUNCTIONS[call], read.function(*read.args))

    @abc.abstractmethod
    def do_step(self, t: float, h: float):
        """One communication step from t of size h, checked (fail): raises StopRequested when the FMU asks
        to end the simulation in it."""

    @abc.abstractmethod
    def prepared(self, port_in, port_out) -> Calls:
        """The loops' calls of a step over two ports of real_port (see the module docstring)."""

    @abc.abstractmethod
    def prepared_read(self, call: str, port) -> PreparedRead:
        """The loops' get_integers or get_booleans (call) over a discrete_port."""

    @abc.abstractmethod
    def compiled_step(self) -> CompiledStep:
        """The compiled loop's step call (see CompiledStep)."""

    @abc.abstractmethod
    def stop_request(self, status: int, t: float, h: float | None) -> StopRequested | None:
        """After do_step(t, h) returned status: the FMU's request to end the simulation, or None. h None:
        the step's size is not known, the request does not say the step was completed."""

    def fail(self, call: str, status: int, t: float, h: float | None = None):
        """What a prepared call's status means, the call (one of LOOP_CALLS) made at simulation time t:
        StopRequested when it was a do_step (of size h) by which the FMU asks to end the simulation
        (stop_request), else the error of a status above warning (_check); nothing for ok or warning."""
        self.time = t
        request = self.stop_request(status, t, h) if call == "do_step" else None
        if request is not None:
            raise request
        self._check(self.FUNCTIONS[call], status)

    def get_state(self) -> ctypes.c_void_p:
        """A copy of the FMU's state, to set_state later and free_state when done."""
        state = ctypes.c_void_p()
        self._call("get_state", ctypes.byref(state))
        return state

    def set_state(self, state: ctypes.c_void_p):
        """Set the FMU back to a state that get_state returned."""
        self._call("set_state", state)

    def free_state(self, state: ctypes.c_void_p):
        self._call("free_state", ctypes.byref(state))

    def terminate(self):
        self._call("terminate")

    def free(self):
        """Free the instance. The shared library stays loaded: unloading an embedded Python is unsafe."""
        if self.component is not None:
            self._typed_functions[self.FUNCTIONS["free"]](self.component)
            self.component = None
