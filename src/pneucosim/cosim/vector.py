"""vector.c's whole-array loops, loaded with ctypes (toolchain.py): the master-side signals of a block of
steps, the time-varying model's perfect-tracking samples and the reference orbit of the rig theory's
worst instant with its friction's describing function, computed by fmu_src/c's formulas (the C
restatement of fmu_src/*.py, equal to it bit for bit) instead of one Python call per value.

Each function returns None when the library is not available (no compiler, PNEUCOSIM_KERNEL=python)
or when a value would raise in Python (a division by zero, a domain error): the caller then runs its
Python loop, which gives the same values or raises the same error.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from ..config.signals import parse_signal
from ..fmu_src import signal_math as sm
from .. import toolchain

SOURCE = Path(__file__).with_name("vector.c")
C_DIR = Path(sm.__file__).with_name("c")  # fmu_src/c: the formulas vector.c includes


@functools.cache
def _library():
    lib, why = toolchain.load(SOURCE, ctypes.CDLL, C_DIR)
    if lib is None:
        return None, why
    p, z = ctypes.c_void_p, ctypes.c_size_t
    lib.pc_signal_block.restype = lib.pc_samples.restype = ctypes.c_int
    lib.pc_signal_block.argtypes = [ctypes.c_int, p, p, p, z, p, z, p]
    lib.pc_samples.argtypes = [p, p, p, p, p, z, z, z, p, z, p, p, p]
    lib.pc_reference_orbit.restype = ctypes.c_int
    lib.pc_reference_orbit.argtypes = [p, ctypes.c_double, ctypes.c_double, p, z, p, p, p, p]
    lib.pc_steady_friction_block.restype = ctypes.c_int
    lib.pc_steady_friction_block.argtypes = [p, z, p, z, p]
    return lib, None


def available() -> tuple[bool, str | None]:
    """(whether the whole-array loops run in C, why not); PNEUCOSIM_KERNEL=c raises when they cannot."""
    return toolchain.chosen(_library, "the compiled array loops")


def _doubles(values) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=float)


def block_signal(signal):
    """f(ts) -> values of a scenario Signal over an array of times: signal_block's C loop when it can, else
    the signal's own block_function (config/signals.make_block_signal); the same values to the bit."""
    kind, params = parse_signal(dict(signal.spec), "signals")
    python = signal.block_function()

    def block(ts):
        fast = signal_block(kind, params, ts)
        return python(ts) if fast is None else fast
    return block


def signal_block(kind: str, params: dict, ts) -> np.ndarray | None:
    """The signal of a parse_signal (kind, params) at every time of ts, or None (module docstring)."""
    if kind not in ("sine", "step", "pulse", "table") or not available()[0]:
        return None
    ts = _doubles(ts)
    times = values = np.zeros(1)
    if kind == "table":
        times, values = _doubles(params["times"]), _doubles(params["values"])
        par = [params["interpolation"]]
    else:
        par = [params[k] for k in {"sine": ("amplitude", "omega", "phase", "offset"), "step": ("time", "before", "after"),
                                   "pulse": ("low", "high", "period", "width", "start")}[kind]]
    par = _doubles(par)
    out = np.empty(len(ts))
    code = _library()[0].pc_signal_block(sm.KINDS[kind], par.ctypes.data, times.ctypes.data, values.ctypes.data,
                                         len(times), ts.ctypes.data, len(ts), out.ctypes.data)
    return out if code == 0 else None


def samples_piece(plant, controller, phi, t, r, base: int, a: int, b: int, dest, state, out) -> bool:
    """theory.samples' rows a .. b - 1 of one piece: t and r hold the times and reference values of rows
    base, base + 1, ...; column j (t, ym, vm, r, bK, c1, sigma, w, q2ff) goes to row dest[j] of out (-1:
    not kept); state: [ym, vm] at row a, advanced to row b. False when Python would raise."""
    p, c = _doubles(tuple(plant)), _doubles(tuple(float(x) for x in controller))
    ph, st = _doubles([x for row in phi for x in row]), np.ascontiguousarray(state, dtype=float)
    t, r, dest = _doubles(t), _doubles(r), np.ascontiguousarray(dest, dtype=np.int64)
    code = _library()[0].pc_samples(p.ctypes.data, c.ctypes.data, ph.ctypes.data, t.ctypes.data, r.ctypes.data,
                                    base, a, b, dest.ctypes.data, out.shape[1], st.ctypes.data, st.ctypes.data + 8,
                                    out.ctypes.data)
    state[:] = st.tolist()
    return code == 0


def reference_orbit(phi, am1: float, bm: float, r, state) -> tuple[np.ndarray, np.ndarray] | None:
    """(ym, vm) of the reference model before each step of r (r[k] held over step k, smc.reference_step with
    phi = smc.transition_matrix), from state = [ym, vm], which is advanced past the last step; None when the
    library is not available or Python would raise."""
    if not available()[0]:
        return None
    ph, r, st = _doubles([x for row in phi for x in row]), _doubles(r), np.ascontiguousarray(state, dtype=float)
    ym, vm = np.empty(len(r)), np.empty(len(r))
    code = _library()[0].pc_reference_orbit(ph.ctypes.data, am1, bm, r.ctypes.data, len(r), st.ctypes.data,
                                            st.ctypes.data + 8, ym.ctypes.data, vm.ctypes.data)
    state[:] = st.tolist()
    return (ym, vm) if code == 0 else None


def steady_friction_block(plant, v) -> np.ndarray | None:
    """rig.friction_damping's force at each velocity of v (LuGre at the bristles' steady state less the
    viscous σ2·v) for plant = RigParams; None when the library is not available, when plant's fields are
    not the C record's or when Python would raise."""
    if not available()[0]:
        return None
    p, v = _doubles(tuple(float(x) for x in plant)), _doubles(v)
    out = np.empty(len(v))
    code = _library()[0].pc_steady_friction_block(p.ctypes.data, len(p), v.ctypes.data, len(v), out.ctypes.data)
    return out if code == 0 else None
