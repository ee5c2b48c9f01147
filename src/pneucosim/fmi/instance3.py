"""One FMI 3.0 co-simulation instance over fmpy's FMU3Slave, with FMUInstance's interface and call order
(instance.py), so that the system, the master and both loops drive FMI 2.0 and FMI 3.0 FMUs alike.

    inst = FMU3Instance(name, info)     # loads binaries/x86_64-<os>/
    inst.instantiate()                  # fmi3InstantiateCoSimulation, no Event Mode, no early return
    inst.set(variable, value) ...       # fmi3SetFloat64 / fmi3SetInt32 / fmi3SetBoolean
    inst.initialize(start_time, stop_time)   # fmi3EnterInitializationMode(start, stop), fmi3ExitInitializationMode
    inst.do_step(t_k, h) ...            # fmi3DoStep, with set_reals / get_reals (fmi3Set/GetFloat64) around it
    inst.terminate()
    inst.free()

Statuses become errors in the one place instance.py has (FMUInstance._check). terminateSimulation from
fmi3DoStep does not raise: the instance appends (its name, the time the step reached) to stop_list,
which the master gives it, and the master ends the run cleanly after that step (cosim/master.py).

Integer (Int32) and Boolean outputs use the FMI 2.0 instance's int buffers (discrete_port): fmi3GetInt32
writes them directly; fmi3GetBoolean writes one-byte fmi3Booleans into a flags array, copied into the ints
after each call (by the closure prepared_get returns in the Python loop, by kernel.c in the compiled one).

prepared() gives the loops what FMUInstance.prepared gives: raw fmi3SetFloat64/fmi3GetFloat64
pointers with their argument tuples (nValues appended), and a do_step with the FMI 2.0 loop's
signature for the Python loop; the compiled loop calls raw_do_step (fmi3DoStep) itself.
"""
from __future__ import annotations

import ctypes
from collections import deque

from fmpy.fmi3 import FMU3Slave

from ..errors import FMUError
from .instance import _SIGINTS, Calls, FMUInstance, _no_call, _unzipped, _watch_sigint
from .model import ModelInfo

C_TYPES = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
           "Boolean": ("Boolean", ctypes.c_bool)}
DISCRETE = {"fmi2GetInteger": "fmi3GetInt32", "fmi2GetBoolean": "fmi3GetBoolean"}  # the master's names -> FMI 3.0's


class FMU3Instance(FMUInstance):
    """One instance of an FMI 3.0 co-simulation FMU; see the module docstring for the call order."""

    fmi_version = 3

    def __init__(self, name: str, info: ModelInfo):
        self.name, self.info = name, info
        self.time = 0.0
        self.log = deque(maxlen=20)
        self._fmu = FMU3Slave(guid=info.guid, unzipDirectory=_unzipped(info),
                              modelIdentifier=info.model_identifier, instanceName=name)
        self._fns = f = self._fmu._functions
        self._do_step, self._set_real, self._get_real = f["fmi3DoStep"], f["fmi3SetFloat64"], f["fmi3GetFloat64"]
        self._flags = [ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()]
        self._refs = tuple(ctypes.byref(x) for x in self._flags)  # eventHandlingNeeded, terminate, earlyReturn, last
        self.stop_list = []  # the master's: (name, time) once fmi3DoStep asked to terminate
        self.component = None
        self.raw_do_step = None
        self._sigints = _SIGINTS[0]
        _watch_sigint()

    def _logger3(self, env, status, category, message):
        self._logger(env, None, status, category, message)

    def instantiate(self):
        try:
            self._fmu.instantiate(loggingOn=True, logMessage=self._logger3)
        except Exception:
            raise self._error("fmi3InstantiateCoSimulation", "null instance") from None
        self.component = self._fmu.component

    def _error(self, function, label):
        return FMUError(self.name, function, self.time, label, self.log)

    def initialize(self, start_time: float, stop_time: float):
        self.time = start_time
        self._call("fmi3EnterInitializationMode", False, 0.0, start_time, True, stop_time)
        self._call("fmi3ExitInitializationMode")

    def set(self, name: str, value):
        """Set one variable by name, converted to its FMI 3.0 type."""
        var = self.info.variables[name]
        fmi_type, ctype = C_TYPES[var.type]
        self._call(f"fmi3Set{fmi_type}", (ctypes.c_uint32 * 1)(var.vr), 1, (ctype * 1)(value), 1)

    def real_port(self, names):
        vrs = (ctypes.c_uint32 * len(names))(*(self.info.variables[n].vr for n in names))
        return vrs, (ctypes.c_double * len(names))()

    def set_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi3SetFloat64", self._set_real(self.component, vrs, len(vrs), values, len(vrs)))

    def get_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi3GetFloat64", self._get_real(self.component, vrs, len(vrs), values, len(vrs)))

    def prepared_get(self, function: str, port):
        """(call, arguments) of fmi3GetInt32 or fmi3GetBoolean (function: the FMI 2.0 name the master uses) over
        a discrete_port; arguments are (instance, vrs, n, values[, n]) as the compiled loop reads them. For
        Booleans the call is a closure over the raw function (call.raw) and its flags array (call.flags)."""
        vrs, values = port
        f = self._fmu.dll[DISCRETE[function]]
        f.restype = ctypes.c_int
        n = ctypes.c_size_t(len(vrs))
        if function == "fmi2GetInteger":
            return f, (ctypes.c_void_p(self.component), vrs, n, values, n)
        flags = (ctypes.c_bool * len(vrs))()

        def call(component, vrs, n, values):
            status = f(component, vrs, n, flags, n)
            values[:] = flags[:]
            return status
        call.raw, call.flags = f, flags
        return call, (ctypes.c_void_p(self.component), vrs, n, values)

    def get_discrete(self, function: str, port):
        if len(port[0]):
            call, args = self.prepared_get(function, port)
            self._check(DISCRETE[function], call(*args))

    def _after_step(self, status, t, h):
        if status <= 2 and self._flags[1].value:
            self.stop_list.append((self.name, self._flags[3].value if status == 2 else t + h))
        return status

    def do_step(self, t: float, h: float):
        self.time = t
        self._check("fmi3DoStep", self._after_step(self._do_step(self.component, t, h, True, *self._refs), t, h))

    def prepared(self, port_in, port_out) -> Calls:
        """The hot-loop calls over two ports of real_port (see the module docstring)."""
        def raw(function):
            f = self._fmu.dll[function]
            f.restype = ctypes.c_int
            return f
        component = ctypes.c_void_p(self.component)
        self.raw_do_step = step = raw("fmi3DoStep")
        refs, yes = self._refs, ctypes.c_bool(True)

        def do_step(component, t, h, flag):  # the Python loop's signature (fmi2DoStep's)
            return self._after_step(step(component, t, h, yes, *refs), t.value, h.value)

        def port(function, vrs, values):
            if not len(vrs):
                return _no_call, ()
            n = ctypes.c_size_t(len(vrs))
            return raw(function), (component, vrs, n, values, n)
        set_real, set_args = port("fmi3SetFloat64", *port_in)
        get_real, get_args = port("fmi3GetFloat64", *port_out)
        return Calls(set_real, set_args, do_step, component, get_real, get_args)

    def fail(self, function: str, status: int, t: float, h: float | None = None):
        """FMUInstance.fail's signature; h is unused: an FMI 3.0 stop request is no failure (stop_list)."""
        self.time = t
        self._check(function.replace("fmi2SetReal", "fmi3SetFloat64").replace("fmi2GetReal", "fmi3GetFloat64")
                    .replace("fmi2DoStep", "fmi3DoStep").replace("fmi2GetInteger", DISCRETE["fmi2GetInteger"])
                    .replace("fmi2GetBoolean", DISCRETE["fmi2GetBoolean"]), status)

    def terminate(self):
        self._call("fmi3Terminate")

    def free(self):
        if self.component is not None:
            self._fns["fmi3FreeInstance"](self.component)
            self.component = None
