"""The C physics of the native FMUs (fmu_src/c) as a ctypes library, for tests that hold it equal to
the Python functions of fmu_src/ bit for bit. Compiled once per test session with the native FMUs'
flags (no fused multiply-add)."""
import ctypes
import math
import struct
import subprocess
from pathlib import Path

from pneucosim.builtin import native, standalone

PY_ERRORS = {0: None, 1: "ZeroDivisionError", 2: "ValueError", 3: "OverflowError", 4: "OverflowError",
             5: "ValueError"}


class CylinderParams(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("M0", "M1", "gain", "friction_coulomb", "friction_stribeck",
                                                 "stribeck_velocity", "disturbance_amplitude")]


RIG_FIELDS = ("bore rod_diameter stroke x0 V01 V02 p_supply p_atm p2_rest p_command_min p_command_max n_poly R_gas "
              "T_gas C_valve b_valve rho0 f_v zeta_v dp_band kappa F_s F_c v_s sigma0 sigma1 sigma2 M0 dac_bits").split()


class RigParams(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in RIG_FIELDS]


class RigDerived(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("A1", "A2", "p1_rest", "omega")]


class ControllerParams(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("q1", "q2", "ff", "fp", "fs", "p", "c1", "delta", "am1", "am2", "bm")] \
        + [("law", ctypes.c_int)] \
        + [(n, ctypes.c_double) for n in ("M_nominal", "gain_nominal", "estimator_gain", "loop_delay", "u_max")]


class Sample(ctypes.Structure):
    _fields_ = [(n, ctypes.c_double) for n in ("u", "e", "S", "w")]


class History(ctypes.Structure):
    _fields_ = [("t", ctypes.POINTER(ctypes.c_double)), ("u", ctypes.POINTER(ctypes.c_double)),
                ("head", ctypes.c_size_t), ("count", ctypes.c_size_t), ("capacity", ctypes.c_size_t)]


D, P, INT = ctypes.c_double, ctypes.POINTER, ctypes.c_int
RP, RD = P(RigParams), P(RigDerived)
SIGNATURES = {
    "pc_mass": (D, [D, P(CylinderParams), P(INT)]),
    "pc_friction": (D, [D, D, P(CylinderParams), P(INT)]),
    "pc_disturbance": (D, [D, D, P(CylinderParams), P(INT)]),
    "pc_acceleration": (D, [D, D, D, D, P(CylinderParams), P(INT)]),
    "pc_rk4_step": (None, [D, P(D), P(D), D, D, P(CylinderParams), P(INT)]),
    "pc_substeps": (D, [D, D, P(INT)]),
    "pc_advance": (None, [D, P(D), P(D), D, D, D, P(CylinderParams), P(INT)]),
    "pc_applied_input": (D, [P(History), D]),
    "pc_prune_history": (None, [P(History), D, D]),
    "pc_advance_delayed": (None, [D, P(D), P(D), P(History), D, D, D, P(CylinderParams), P(INT)]),
    "pc_held_pieces": (None, [D, P(History), D, D, D, ctypes.c_void_p, ctypes.c_void_p, P(INT)]),
    "pc_rig_derive": (RigDerived, [RP, P(INT)]),
    "pc_rig_clip": (D, [D, D, D]),
    "pc_rig_dac": (D, [D, RP, P(INT)]),
    "pc_rig_commands": (None, [D, RP, RD, P(D), P(D), P(INT)]),
    "pc_rig_pneumatic_force": (D, [D, D, RP, RD]),
    "pc_rig_flow_function": (D, [D, D, P(INT)]),
    "pc_rig_mass_flow": (D, [D, D, RP, P(INT)]),
    "pc_rig_stribeck": (D, [D, RP, P(INT)]),
    "pc_rig_lugre": (D, [D, D, RP, P(D), P(INT)]),
    "pc_rig_derivatives": (None, [P(D), D, D, RP, RD, P(D), P(INT)]),
    "pc_rig_end_stop": (None, [P(D), RP]),
    "pc_rig_rk4_step": (None, [P(D), D, D, D, RP, RD, P(INT)]),
    "pc_rig_rest_state": (None, [RP, RD, P(D)]),
    "pc_rig_advance": (None, [P(D), D, D, D, RP, P(INT)]),
    "pc_rig_advance_delayed": (None, [D, P(D), P(History), D, D, D, RP, P(INT)]),
    "pc_rig_position_mm": (D, [D, D, RP]),
    "pc_sat": (D, [D]),
    "pc_surface": (D, [D, D, D]),
    "pc_bound": (D, [D, D, D, D, D, D, P(ControllerParams)]),
    "pc_switching": (D, [D, P(ControllerParams), P(INT)]),
    "pc_control": (Sample, [D, D, D, D, D, P(ControllerParams), P(INT)]),
    "pc_measure": (Sample, [D, D, D, D, D, P(ControllerParams)]),
    "pc_delay_split": (None, [D, P(D), P(D), P(INT)]),
    "pc_command_bound": (D, [D, P(ControllerParams), P(INT)]),
    "pc_clip": (D, [D, D]),
    "pc_pending": (D, [P(D), ctypes.c_size_t, D]),
    "pc_applied": (D, [P(D), D]),
    "pc_estimate": (D, [D, D, D, D, D, D]),
    "pc_implicit_command": (D, [D, D, D, D, P(INT)]),
    "pc_equivalent_command": (D, [D, D, D, D, D, D, P(INT)]),
    "pc_model_law": (D, [D, D, D, P(ControllerParams), INT, D, P(D), P(D), ctypes.c_size_t, P(INT)]),
    "pc_quantize": (D, [D, D, P(INT)]),
    "pc_transition_matrix": (None, [D, D, D, D * 4, P(INT)]),
    "pc_reference_step": (None, [P(D), P(D), D, D * 4, D, D, P(INT)]),
    "pc_sine": (D, [D, D, D, D, D, P(INT)]),
    "pc_step": (D, [D, D, D, D]),
    "pc_pulse": (D, [D, D, D, D, D, D, P(INT)]),
    "pc_table": (D, [D, P(D), P(D), ctypes.c_size_t, INT, P(INT)]),
    "pc_grid_time": (D, [D, D, D, P(INT)]),
}


def compile_library(folder: Path) -> ctypes.CDLL:
    """The physics files compiled into folder/physics.so and loaded with their signatures."""
    out = folder / "physics.so"
    sources = [str(native.C_DIR / f) for f in ("cylinder.c", "rig.c", "smc.c", "signal_math.c", "pymath.c")]
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", *native.FLAGS, f"-I{native.C_DIR}", "-o", str(out),
                                            *sources, "-lm"], check=True, capture_output=True)
    lib = ctypes.CDLL(str(out))
    for name, (restype, argtypes) in SIGNATURES.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    return lib


def same(a: float, b: float) -> bool:
    """Bit for bit, except that any nan equals any nan."""
    if math.isnan(a) and math.isnan(b):
        return True
    return struct.pack("<d", a) == struct.pack("<d", b)


def history(pairs) -> History:
    """A C history holding the (t_j, u_j) pairs; keeps its arrays alive on the object."""
    n = max(len(pairs), 1)
    t, u = (ctypes.c_double * n)(*(p[0] for p in pairs)), (ctypes.c_double * n)(*(p[1] for p in pairs))
    h = History(ctypes.cast(t, P(D)), ctypes.cast(u, P(D)), 0, len(pairs), n)
    h._keep = (t, u)
    return h


def call(function, *args):
    """(result, exception class name or None) of a C function whose last argument is its error flag."""
    err = ctypes.c_int(0)
    result = function(*args, ctypes.byref(err))
    return result, PY_ERRORS[err.value]


def python(function, *args):
    """(result, exception class name or None) of a Python function."""
    try:
        return function(*args), None
    except (ZeroDivisionError, ValueError, OverflowError) as exc:
        return None, type(exc).__name__
