"""One FMI 3.0 co-simulation instance over fmpy's FMU3Slave: FMI3Instance, the FMI 3.0 side of the
instance protocol (fmi/protocol.py: the call order, the checks, the loops' prepared calls).

    inst = FMI3Instance(name, info)     # binaries/x86_64-<os>/
    inst.instantiate()                  # fmi3InstantiateCoSimulation, no Event Mode, no early return
    inst.set(variable, value) ...       # fmi3SetFloat64 / fmi3SetInt32 / fmi3SetBoolean
    inst.initialize(start_time, stop_time)   # fmi3EnterInitializationMode(start, stop), fmi3ExitInitializationMode
    inst.do_step(t_k, h) ...            # fmi3DoStep, with set_reals / get_reals (fmi3Set/GetFloat64) around it
    inst.terminate()
    inst.free()

fmi3DoStep writes its four output arguments into the instance's DoStepOutputs, in every loop (the
compiled one too: compiled_step gives kernel.c their address). FMI 3.0's way for an FMU to end the
simulation (stop_request): fmi3DoStep succeeds (ok or warning) with terminateSimulation = true; the FMU
did the whole step (completed). A failed step that also says terminateSimulation stays a failure.

Integer (Int32) and Boolean outputs use the protocol's int buffers (discrete_port): fmi3GetInt32 writes
them directly; fmi3GetBoolean writes one-byte fmi3Booleans into a flags array, copied into the ints
after each call (by the function prepared_read gives the Python loop, by kernel.c in the compiled one).
The set and get calls take nValues after the values (= the number of value references: scalars only).
"""
from __future__ import annotations

import ctypes

from fmpy.fmi3 import FMU3Slave

from ..errors import StopRequested
from . import fmpy_adapter
from .model import ModelInfo
from .protocol import Calls, CompiledStep, FMIInstance, PreparedRead, no_call

__all__ = ["DoStepOutputs", "FMI3Instance", "FMU3Instance"]
C_TYPES = {"Real": ("Float64", ctypes.c_double), "Integer": ("Int32", ctypes.c_int32),
           "Boolean": ("Boolean", ctypes.c_bool)}


class DoStepOutputs(ctypes.Structure):
    """fmi3DoStep's output arguments (kernel.c's pc_step_outputs)."""

    _fields_ = [("event_handling_needed", ctypes.c_bool), ("terminate_simulation", ctypes.c_bool),
                ("early_return", ctypes.c_bool), ("last_successful_time", ctypes.c_double)]


class FMI3Instance(FMIInstance):
    """One instance of an FMI 3.0 co-simulation FMU; see the module docstring."""

    fmi_version = 3
    FUNCTIONS = {"set_reals": "fmi3SetFloat64", "do_step": "fmi3DoStep", "get_reals": "fmi3GetFloat64",
                 "get_integers": "fmi3GetInt32", "get_booleans": "fmi3GetBoolean",
                 "instantiate": "fmi3InstantiateCoSimulation", "enter_initialization": "fmi3EnterInitializationMode",
                 "exit_initialization": "fmi3ExitInitializationMode", "get_state": "fmi3GetFMUState",
                 "set_state": "fmi3SetFMUState", "free_state": "fmi3FreeFMUState", "terminate": "fmi3Terminate",
                 "free": "fmi3FreeInstance"}
    FMPY_CLASS = FMU3Slave  # fmpy's class of the interface (fmi/exchange.py: its Model Exchange one)
    MORE_FUNCTIONS = ("fmi3SetInt32", "fmi3SetBoolean")  # the other FMI functions it calls

    def __init__(self, name: str, info: ModelInfo):
        self._fmu = fmpy_adapter.open_slave(self.FMPY_CLASS, name, info)
        super().__init__(name, info, fmpy_adapter.typed_functions(self._fmu))
        f = self._typed_functions
        self._do_step, self._set_real, self._get_real = f.get("fmi3DoStep"), f["fmi3SetFloat64"], f["fmi3GetFloat64"]
        self.step_outputs = DoStepOutputs()
        self._output_refs = tuple(ctypes.byref(ctype.from_buffer(self.step_outputs, getattr(DoStepOutputs, field).offset))
                                  for field, ctype in DoStepOutputs._fields_)

    def _logger3(self, env, status, category, message):
        self._logger(status, message)

    def _new_component(self):
        self._fmu.instantiate(loggingOn=True, logMessage=self._logger3)
        return self._fmu.component

    def enter_initialization(self, start_time: float, stop_time: float):
        self._call("enter_initialization", False, 0.0, start_time, True, stop_time)

    def set(self, name: str, value):
        var = self.info.variables[name]
        fmi_type, ctype = C_TYPES[var.type]
        function = f"fmi3Set{fmi_type}"
        self._check(function, self._typed_functions[function](self.component, (ctypes.c_uint32 * 1)(var.vr), 1,
                                                        (ctype * 1)(value), 1))

    def set_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi3SetFloat64", self._set_real(self.component, vrs, len(vrs), values, len(vrs)))

    def get_reals(self, port):
        vrs, values = port
        if len(vrs):
            self._check("fmi3GetFloat64", self._get_real(self.component, vrs, len(vrs), values, len(vrs)))

    def prepared_read(self, call: str, port) -> PreparedRead:
        """args are (instance, vrs, n, values[, n]): kernel.c reads the first four. For Booleans the
        function is a closure over the raw function and its flags array."""
        vrs, values = port
        f = fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS[call])
        n = ctypes.c_size_t(len(vrs))
        if call == "get_integers":
            return PreparedRead(f, (ctypes.c_void_p(self.component), vrs, n, values, n), f)
        flags = (ctypes.c_bool * len(vrs))()

        def read_booleans(component, vrs, n, values):
            status = f(component, vrs, n, flags, n)
            values[:] = flags[:]
            return status
        return PreparedRead(read_booleans, (ctypes.c_void_p(self.component), vrs, n, values), f, flags)

    def do_step(self, t: float, h: float):
        self.time = t
        status = self._do_step(self.component, t, h, True, *self._output_refs)
        if status > 1 or self.step_outputs.terminate_simulation:
            self.fail("do_step", status, t, h)

    def prepared(self, port_in, port_out) -> Calls:
        """The step's call has the Python loop's signature (Calls) and sends a stop request to fail itself."""
        component = ctypes.c_void_p(self.component)
        step, refs, yes = fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS["do_step"]), self._output_refs, ctypes.c_bool(True)
        outputs = self.step_outputs

        def do_step(component, t, h, no_prior_state):
            status = step(component, t, h, yes, *refs)
            if outputs.terminate_simulation and status <= 1:
                self.fail("do_step", status, t.value, h.value)
            return status

        def port(call, vrs, values):
            if not len(vrs):
                return no_call, ()
            n = ctypes.c_size_t(len(vrs))
            return fmpy_adapter.raw_function(self._fmu, self.FUNCTIONS[call]), (component, vrs, n, values, n)
        set_real, set_args = port("set_reals", *port_in)
        get_real, get_args = port("get_reals", *port_out)
        return Calls(set_real, set_args, do_step, component, get_real, get_args)

    def compiled_step(self) -> CompiledStep:
        return CompiledStep(fmpy_adapter.raw_function(self._fmu, "fmi3DoStep"), ctypes.addressof(self.step_outputs))

    def stop_request(self, status: int, t: float, h: float | None) -> StopRequested | None:
        """terminateSimulation after a step that succeeded: the FMU did the whole step and asks to end."""
        if status > 1 or not self.step_outputs.terminate_simulation:
            return None
        return StopRequested(self.name, t, True)


FMU3Instance = FMI3Instance  # the former name
