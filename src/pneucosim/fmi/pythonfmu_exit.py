"""pythonfmu 0.7.0's fault at process exit, cured for the plain pythonfmu FMUs that pneucosim hosts.

Its binary releases its global interpreter state twice when the process exits: the C++ destructor of
its std::shared_ptr<PyState> runs first, then its ELF destructor assigns nullptr to the destroyed
pointer and releases the freed block again, a write into freed memory that may abort the host much
later ("corrupted double-linked list"). pneucosim's own FMUs hide pythonfmu's binary behind their
loader, which cures it for every host (builtin/loader/linux64.c). A plain pythonfmu binary exports
finalizePythonInterpreter (pyState = nullptr): called before the C exit handlers, here from Python's
atexit, it leaves nothing to release twice. Instances not freed keep their own references.
(docs/reliability.md, "At exit"; tests/test_exit.py.)
"""
from __future__ import annotations

import atexit

_FINALIZERS: dict = {}  # library path -> finalizePythonInterpreter of a plain pythonfmu binary loaded here


def keep(dll):
    """Note a loaded FMU binary (a ctypes library) if it is a plain pythonfmu one."""
    finalize = getattr(dll, "finalizePythonInterpreter", None)
    if finalize is not None:
        finalize.restype, finalize.argtypes = None, []
        _FINALIZERS.setdefault(dll._name, finalize)


@atexit.register
def release():
    """Drop the global interpreter state of every plain pythonfmu binary loaded in this process."""
    for finalize in _FINALIZERS.values():
        finalize()
