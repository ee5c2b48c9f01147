"""The C toolchain every part of pneucosim builds with: the C compiler ($CC, cc or gcc), the mingw-w64
cross compiler for win64 binaries, and compile-and-cache for the small C helpers loaded with ctypes:
the master's stepping loop (cosim/kernel.c), the time-varying model's recursion
(analysis/theory/recursion.c) and the whole-array loops over fmu_src/c's formulas (cosim/vector.c).
The FMU builds (builtin/native.py, builtin/standalone.py) take the compilers from here.

Each helper is compiled into the cache folder (files.cache_dir(): $PNEUCOSIM_CACHE, else
$XDG_CACHE_HOME/pneucosim, else ~/.cache/pneucosim), named by the hash of its source and flags, under
a file lock and renamed into place (parallel workers build it once). -ffp-contract=off: no fused
multiply-add, so the C code rounds exactly as the Python it restates. Every caller keeps a pure-Python
path with the same results for machines without a compiler; PNEUCOSIM_KERNEL=python chooses it, =c
makes a missing library an error, auto (the default) uses the library when it can be built.
"""
from __future__ import annotations

import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from . import files
from .errors import BuildError, ScenarioError

FLAGS = ["-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall"]
CHOICES = ("auto", "c", "python")
MINGW = "x86_64-w64-mingw32-gcc"


def compiler() -> list[str]:
    """The C compiler command: $CC, else cc, else gcc."""
    if os.environ.get("CC"):
        return shlex.split(os.environ["CC"])
    for name in ("cc", "gcc"):
        if shutil.which(name):
            return [shutil.which(name)]
    raise BuildError("no C compiler (cc/gcc not found): install gcc (e.g. apt-get install gcc)")


def mingw() -> str | None:
    """The mingw-w64 cross compiler for win64 binaries ($PNEUCOSIM_MINGW, else on PATH), or None."""
    return os.environ.get("PNEUCOSIM_MINGW") or shutil.which(MINGW)


def cache_dir() -> Path:
    return files.cache_dir()


def choice() -> str:
    """PNEUCOSIM_KERNEL: auto (default), c or python."""
    value = os.environ.get("PNEUCOSIM_KERNEL", "auto") or "auto"
    if value not in CHOICES:
        raise ScenarioError(f"PNEUCOSIM_KERNEL: expected one of {', '.join(CHOICES)}, got {value!r}")
    return value


def library_path(source: Path, include: Path | None = None) -> Path:
    """Where the compiled library of this source, flags and platform lives (with include: every .c and .h
    of that folder, which the source includes, enters the name too)."""
    text = source.read_bytes() + b"".join(f.name.encode() + f.read_bytes() for f in _included(include))
    key = hashlib.sha256(text + " ".join(FLAGS + [sys.platform]).encode()).hexdigest()[:16]
    return cache_dir() / f"{source.stem}-{key}.so"


def _included(include: Path | None) -> list[Path]:
    return [] if include is None else sorted(f for f in include.iterdir() if f.suffix in (".c", ".h"))


def build(source: Path, include: Path | None = None) -> Path:
    """Compile source (with include on the include path) into the cache unless it is there; returns the
    library's path. Raises BuildError (no compiler), OSError or RuntimeError (the compiler's last line)
    when it cannot be built."""
    from filelock import FileLock

    path = library_path(source, include)
    if path.exists():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path.parent / f".{source.stem}.lock")):
        if path.exists():
            return path
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{source.stem}-", suffix=".so")
        os.close(fd)
        try:
            cc = compiler()
            proc = subprocess.run(cc + FLAGS + ([f"-I{include}"] if include else []) + ["-o", tmp, str(source), "-lm"], capture_output=True, text=True)
            if proc.returncode != 0:
                detail = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
                raise RuntimeError(f"{Path(cc[0]).name} could not compile {source.name}: {detail}")
            os.replace(tmp, path)
        finally:
            Path(tmp).unlink(missing_ok=True)
    return path


@functools.cache
def load(source: Path, loader, include: Path | None = None):
    """(library, None) or (None, why it is not available); built and loaded once per process.
    loader: ctypes.CDLL (releases the GIL during calls) or ctypes.PyDLL (keeps it)."""
    if sys.platform == "win32":
        return None, "the compiled helpers are built on Linux and macOS only"
    try:
        return loader(str(build(source, include))), None
    except Exception as exc:  # noqa: BLE001 - any failure means: use the Python path
        return None, f"{type(exc).__name__}: {exc}"


def chosen(library, what: str) -> tuple[bool, str | None]:
    """(use the compiled helper, why not) under PNEUCOSIM_KERNEL; library() -> (function or None, why)."""
    wanted = choice()
    if wanted == "python":
        return False, "PNEUCOSIM_KERNEL=python"
    function, why = library()
    if function is None and wanted == "c":
        raise BuildError(f"PNEUCOSIM_KERNEL=c: {what} is not available: {why}")
    return function is not None, why
