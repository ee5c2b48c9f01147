"""The instance protocol (fmi/protocol.py): FMI2Instance and FMI3Instance are siblings that do the same
neutral operations, each with its own FMI functions, and give the same bits on the native FMUs; and
fmpy's undocumented API that fmi/fmpy_adapter.py relies on (the slaves' `_functions` and `dll`) is still
there: these tests fail when fmpy changes it."""
import ctypes
import math
import re
import struct
from pathlib import Path

import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

import pneucosim
from pneucosim.errors import FMUError, StopRequested
from pneucosim.fmi import fmpy_adapter
from pneucosim.fmi.instance import FMI2Instance
from pneucosim.fmi.instance3 import FMI3Instance
from pneucosim.fmi.model import model_info
from pneucosim.fmi.protocol import OPERATIONS, FMIInstance

pytestmark = pytest.mark.integration
VERSIONS = {2: (FMI2Instance, FMU2Slave, "native_fmu_dir"), 3: (FMI3Instance, FMU3Slave, "native3_fmu_dir")}
RIG = {"dead_time": 2.5e-3, "v_from_y": True, "y_quantum": 0.01, "y_offset": 5.0, "kappa": 1e-4, "dac_bits": 12}
H = 1e-3
NOT_STATUS = ("instantiate", "free")  # their functions return the instance and nothing


def _rig(version, request):
    cls, _, fixture = VERSIONS[version]
    return cls("rig", model_info(request.getfixturevalue(fixture) / "PneumaticRig.fmu"))


def test_the_two_versions_are_siblings_with_one_table_of_operations():
    for version, (cls, _, _) in VERSIONS.items():
        assert issubclass(cls, FMIInstance) and cls.fmi_version == version and not cls.__abstractmethods__
        assert set(cls.FUNCTIONS) == set(OPERATIONS)
        assert all(f.startswith(f"fmi{version}") for f in (*cls.FUNCTIONS.values(), *cls.MORE_FUNCTIONS))
    assert not issubclass(FMI2Instance, FMI3Instance) and not issubclass(FMI3Instance, FMI2Instance)


def test_fmpys_undocumented_api_is_read_in_the_adapter_only():
    src = Path(pneucosim.__file__).parent
    users = sorted(p.name for p in src.rglob("*.py") if re.search(r"\._functions\b|\b(?:_fmu|slave)\.dll\b", p.read_text()))
    assert users == ["fmpy_adapter.py"]


@pytest.mark.parametrize("version", [2, 3])
def test_fmpys_slave_still_has_what_the_adapter_relies_on(version, request):
    """_functions: every FMI function the instance calls, typed, returning the status as an int (but
    the two that return the instance and nothing); dll: the ctypes library, whose [] gives a new pointer
    object of the same function without argtypes (the loops' calls)."""
    cls, slave_class, fixture = VERSIONS[version]
    slave = fmpy_adapter.open_slave(slave_class, "rig", model_info(request.getfixturevalue(fixture) / "PneumaticRig.fmu"))
    assert fmpy_adapter.typed_functions(slave) is slave._functions and isinstance(slave._functions, dict)
    for operation, name in [*cls.FUNCTIONS.items(), *((None, n) for n in cls.MORE_FUNCTIONS)]:
        typed = slave._functions[name]
        assert typed.argtypes, name
        assert (typed.restype is ctypes.c_int) != (operation in NOT_STATUS), name
    assert isinstance(slave.dll, ctypes.CDLL) and fmpy_adapter.library(slave) is slave.dll
    step = cls.FUNCTIONS["do_step"]
    raw = fmpy_adapter.raw_function(slave, step)
    assert raw is not slave._functions[step] and raw.argtypes is None and raw.restype is ctypes.c_int
    assert ctypes.cast(raw, ctypes.c_void_p).value == ctypes.cast(slave._functions[step], ctypes.c_void_p).value


def _steps(inst, u, out, k0, k1):
    """Steps k0 .. k1 - 1 through the neutral operations; the outputs after each as exact bit patterns."""
    trace = []
    for k in range(k0, k1):
        u[1][0] = 2.0 * math.sin(5.0 * k * H)
        inst.set_reals(u)
        inst.do_step(k * H, H)
        inst.get_reals(out)
        trace.append(struct.pack("<2d", *out[1]))
    return trace


def _run(inst):
    """dac_bits and v_from_y read back, 200 steps, then 100 steps again from the state saved after 100."""
    inst.instantiate()
    try:
        for name, value in RIG.items():
            inst.set(name, value)
        inst.initialize(0.0, 1.0)
        ints, flags = inst.discrete_port(["dac_bits"]), inst.discrete_port(["v_from_y"])
        inst.get_integers(ints)
        inst.get_booleans(flags)
        u, out = inst.real_port(["u"]), inst.real_port(["y", "p1"])
        first = _steps(inst, u, out, 0, 100)
        state = inst.get_state()
        second = _steps(inst, u, out, 100, 200)
        inst.set_state(state)
        again = _steps(inst, u, out, 100, 200)
        inst.free_state(state)
        inst.terminate()
    finally:
        inst.free()
    assert inst.component is None
    return (ints[1][0], flags[1][0]), first + second, again


def test_the_same_operations_give_both_versions_the_same_bits_and_restore_a_state(request):
    results = {version: _run(_rig(version, request)) for version in VERSIONS}
    for discrete, trace, again in results.values():
        assert discrete == (12, 1)
        assert len(set(trace)) > 150 and again == trace[100:]  # the outputs move; the restored run repeats them
    assert results[2] == results[3]


@pytest.mark.parametrize("version", [2, 3])
def test_a_failed_call_names_the_versions_function(version, request):
    inst = _rig(version, request)
    inst.instantiate()
    try:
        with pytest.raises(FMUError, match=VERSIONS[version][0].FUNCTIONS["get_reals"]):
            inst.fail("get_reals", 3, 0.5)
        inst.fail("do_step", 1, 0.5, H)  # a warning is no failure and asks nothing
    finally:
        inst.free()


def test_an_fmi3_terminate_simulation_is_a_completed_stop_request(request):
    """fmi3DoStep's terminateSimulation after a successful step is StopRequested from fail, as FMI 2.0's
    discard that asks to stop; after a failed step it stays the failure."""
    inst = _rig(3, request)
    inst.step_outputs.terminate_simulation = True
    with pytest.raises(StopRequested) as stop:
        inst.fail("do_step", 0, 0.25, H)
    assert (stop.value.instance, stop.value.time, stop.value.completed) == ("rig", 0.25, True)
    with pytest.raises(FMUError, match="fmi3DoStep failed with status discard"):
        inst.fail("do_step", 2, 0.25, H)
