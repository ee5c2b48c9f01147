"""fmpy's FMU2Slave and FMU3Slave as the instances use them: the one module that relies on what fmpy
does not document (tests/test_fmi_protocol.py fails when fmpy changes it).

fmpy's slaves (fmpy/fmi1.py, class _FMU, the base of fmi2._FMU2 and fmi3._FMU3) keep the loaded binary
in `dll` (a ctypes.CDLL) and every FMI function of their version in the private dict `_functions`:
name -> the ctypes function `getattr(dll, name)`, with argtypes and restype (c_int: the status) taken
from the annotations of the Python wrapper of that name. The wrappers raise on a status above warning;
the instances need the status itself, so they call these functions (typed_functions). For the loops
they take new pointer objects of the same functions without argtypes (raw_function: `dll[name]` makes a
new object on every lookup), so that ctypes converts nothing per call.

Each FMU is extracted once per process (open_slave); the folders are removed at exit (remove_extracted).
"""
from __future__ import annotations

import atexit
import ctypes
import shutil
import tempfile

from fmpy import extract

from .model import ModelInfo

_EXTRACTED: dict = {}


def _unzipped(info: ModelInfo) -> str:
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


def open_slave(slave_class, name: str, info: ModelInfo):
    """An fmpy slave (FMU2Slave or FMU3Slave) of the FMU, its binary loaded, not yet instantiated."""
    return slave_class(guid=info.guid, unzipDirectory=_unzipped(info), modelIdentifier=info.model_identifier,
                       instanceName=name)


def typed_functions(slave) -> dict:
    """FMI function name -> fmpy's ctypes function with argtypes; each returns the status as an int."""
    return slave._functions


def raw_function(slave, name: str):
    """A new pointer object of the FMI function `name` without argtypes, returning the status as an int."""
    function = slave.dll[name]
    function.restype = ctypes.c_int
    return function


def library(slave) -> ctypes.CDLL:
    """The slave's loaded binary."""
    return slave.dll
