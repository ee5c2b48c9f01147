"""The compiled stepping loop (kernel.c): compiled once per machine (toolchain.py), loaded with ctypes.

Each of the six FMI calls of a step costs about 0.4 µs of ctypes plus the Python loop around it
when the master makes it from Python (docs/performance.md). kernel.c runs a whole block of steps
with the same calls, links and status checks in C, in the order of the run's schedule (handed over as
(op, unit) items: cosim/schedule.py), and cosim/blocks.py runs the observers once per block on numpy
arrays (observer.py, block mode). The results are the same to the bit: the same
calls with the same arguments in the same order, t_k = t0 + k·h from the integer k in both, and the
kernel is compiled with -ffp-contract=off (no fused multiply-add).

toolchain.py builds it into the cache folder; build_fmus.py builds it with the FMUs, and the first run
builds it when it is missing. Without a compiler the master uses its Python loop (same results,
slower). PNEUCOSIM_KERNEL=python chooses the Python loop, =c requires the compiled one.
"""
from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import numpy as np

from ..fmi.protocol import LOOP_CALLS
from .. import toolchain

SOURCE = Path(__file__).with_name("kernel.c")
DONE, FAILED, NOT_FINITE = 0, 1, 2

_p = ctypes.c_void_p


class _Copy(ctypes.Structure):
    _fields_ = [("dst", _p), ("src", _p)]


class _Unit(ctypes.Structure):
    _fields_ = [("component", _p), ("set_real", _p), ("set_vr", _p), ("n_set", ctypes.c_size_t),
                ("set_values", _p), ("do_step", _p), ("get_real", _p), ("get_vr", _p),
                ("n_get", ctypes.c_size_t), ("get_values", _p), ("links", _p), ("n_links", ctypes.c_size_t),
                ("fmi3", ctypes.c_int), ("step_outputs", _p)]


class _Get(ctypes.Structure):
    _fields_ = [("component", _p), ("get", _p), ("vr", _p), ("n", ctypes.c_size_t), ("values", _p),
                ("unit", ctypes.c_long), ("call", ctypes.c_int), ("fmi3", ctypes.c_int), ("flags", _p)]


class _Op(ctypes.Structure):
    _fields_ = [("op", ctypes.c_int), ("unit", ctypes.c_size_t)]


class _Loop(ctypes.Structure):
    _fields_ = [("units", _p), ("n_units", ctypes.c_size_t), ("ops", _p), ("n_ops", ctypes.c_size_t),
                ("drives", _p), ("n_drives", ctypes.c_size_t), ("taps", _p), ("n_taps", ctypes.c_size_t),
                ("watch", _p), ("n_watch", ctypes.c_size_t), ("gets", _p), ("n_gets", ctypes.c_size_t),
                ("itaps", _p), ("n_itaps", ctypes.c_size_t)]


class _Failure(ctypes.Structure):
    _fields_ = [("unit", ctypes.c_long), ("call", ctypes.c_int), ("status", ctypes.c_int)]


def library_path() -> Path:
    return toolchain.library_path(SOURCE)


@functools.cache
def _library():
    """(pc_run, None) or (None, why the compiled loop is not available); once per process."""
    lib, why = toolchain.load(SOURCE, ctypes.PyDLL)  # PyDLL: the GIL stays held; the FMUs' Python runs inside the calls
    if lib is None:
        return None, why
    run = lib.pc_run
    run.restype = ctypes.c_int
    run.argtypes = [ctypes.POINTER(_Loop), ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_long,
                    ctypes.c_long, _p, _p, ctypes.POINTER(ctypes.c_long), ctypes.POINTER(_Failure)]
    return run, None


def available() -> tuple[bool, str | None]:
    """(whether runs use the compiled loop, why not); PNEUCOSIM_KERNEL=c raises when it cannot."""
    return toolchain.chosen(_library, "the compiled loop")


def _address(slot) -> int:
    """The address of one element, a double or an int: (ctypes array, index)."""
    values, i = slot
    return ctypes.addressof(values) + i * ctypes.sizeof(values._type_)


def _pointer(function) -> int | None:
    return ctypes.cast(function, _p).value


def _get(fmu, call: str, read, unit: int) -> _Get:
    """One Integer or Boolean read (protocol.PreparedRead) of the instance fmu, the unit-th in order."""
    _, vrs, n, values = read.args[:4]
    return _Get(read.args[0].value, _pointer(read.raw), ctypes.addressof(vrs), n.value, ctypes.addressof(values),
                unit, LOOP_CALLS.index(call), int(fmu.fmi_version == 3),
                None if read.flags is None else ctypes.addressof(read.flags))


class CompiledLoop:
    """One run's units, schedule, driven inputs, taps and watched taps as kernel.c's structures."""

    def __init__(self, units, items, drives: list, taps: list, watch: list[int], rows: int,
                 gets=(), itaps=()):
        """units: master.Unit records of prepared instances (fmi.protocol.FMIInstance), in stepping order;
        items: the schedule of one step as (op, unit index) pairs (schedule.Coupling.items); drives and taps: (ctypes array, index) slots of doubles; watch: indices into taps; rows: the largest
        block; gets: master.Execution.gets (the Integer and Boolean reads); itaps: int slots, tapped after taps."""
        self.run_block = _library()[0]
        self.units = list(units)
        self._keep = []  # every ctypes object the structures point into
        array = (_Unit * len(units))()
        for i, u in enumerate(units):
            links = (_Copy * max(1, len(u.links)))(*[_Copy(_address((d, a)), _address((s, b))) for d, a, s, b in u.links])
            self._keep.append(links)
            step = u.fmu.compiled_step()
            fields = dict(component=u.component.value, do_step=_pointer(step.do_step), links=ctypes.addressof(links),
                          n_links=len(u.links), fmi3=int(u.fmu.fmi_version == 3), step_outputs=step.outputs)
            if u.set_args:
                _, vrs, n, values = u.set_args[:4]
                fields.update(set_real=_pointer(u.set_real), set_vr=ctypes.addressof(vrs), n_set=n.value,
                              set_values=ctypes.addressof(values))
            if u.get_args:
                _, vrs, n, values = u.get_args[:4]
                fields.update(get_real=_pointer(u.get_real), get_vr=ctypes.addressof(vrs), n_get=n.value,
                              get_values=ctypes.addressof(values))
            array[i] = _Unit(**fields)
        drive_p = (_p * max(1, len(drives)))(*map(_address, drives))
        tap_p = (_p * max(1, len(taps)))(*map(_address, taps))
        watch_a = (ctypes.c_size_t * max(1, len(watch)))(*watch)
        order = [u.fmu for u in units]
        get_a = (_Get * max(1, len(gets)))(*[_get(fmu, call, read, order.index(fmu)) for fmu, call, read in gets])
        itap_p = (_p * max(1, len(itaps)))(*map(_address, itaps))
        ops = (_Op * max(1, len(items)))(*[_Op(op, unit) for op, unit in items])
        self._keep += [array, ops, drive_p, tap_p, watch_a, get_a, itap_p, list(gets)]
        self.loop = _Loop(ctypes.addressof(array), len(units), ctypes.addressof(ops), len(items),
                          ctypes.addressof(drive_p), len(drives), ctypes.addressof(tap_p), len(taps),
                          ctypes.addressof(watch_a), len(watch), ctypes.addressof(get_a), len(gets),
                          ctypes.addressof(itap_p), len(itaps))
        self.drive = np.zeros((rows, len(drives)))
        self.tap = np.zeros((rows, len(taps) + len(itaps)))
        self._tapped = list(taps) + list(itaps)  # the slots behind tap's columns, for capture
        self._done, self._failure = ctypes.c_long(), _Failure()

    def run(self, t0: float, h: float, step: float, k0: int, m: int):
        """Steps k0 .. k0 + m - 1 from self.drive's first m rows into self.tap's; returns (steps done,
        outcome: DONE, NOT_FINITE, or (unit, call, status) of the call that failed or of the FMI 3.0
        do_step that asked to terminate the simulation; call is one of protocol.LOOP_CALLS)."""
        code = self.run_block(ctypes.byref(self.loop), t0, h, step, k0, m, self.drive.ctypes.data,
                              self.tap.ctypes.data, ctypes.byref(self._done), ctypes.byref(self._failure))
        f = self._failure
        if code == FAILED:
            return self._done.value, (self.units[f.unit], LOOP_CALLS[f.call], f.status)
        return self._done.value, code

    def capture(self, row: int):
        """tap[row] = the tapped values now, as kernel.c writes a row after a step (step 4): for a step
        completed outside the kernel (cosim/stops.py); an int slot's value becomes a double exactly."""
        for j, (values, i) in enumerate(self._tapped):
            self.tap[row, j] = values[i]
