"""Make the linux64 binary of a pythonfmu FMU load in any FMI host, not only inside Python.

Why: since pythonfmu 0.6.3 the FMU binary is not linked against libpython, so a C/C++ host fails
with `undefined symbol: _Py_NoneStruct` (or a segfault). Linking libpython alone is not enough:
Python's extension modules (math, _ctypes, ...) are not linked against libpython either and need
its symbols in the global namespace, while hosts load the FMU with RTLD_LOCAL. And under a clean
environment the embedded interpreter derives its home from the first `python3` on PATH, which may
be another Python installation (`ModuleNotFoundError: No module named 'math'`).

What: a tiny shared library (the "pyhome shim", compiled here with the system C compiler) whose
constructor, when Python is not initialised yet,
    1. sets PYTHONHOME to the build interpreter's home (sys.base_prefix) if PYTHONHOME is unset,
    2. re-opens the already loaded libpython with RTLD_NOLOAD | RTLD_GLOBAL, which makes its
       symbols global for the extension modules the embedded interpreter imports later.
The shim is placed next to the FMU binary in binaries/linux64/; the shim and libpython become
DT_NEEDED entries of the FMU binary (patchelf), with RUNPATH `$ORIGIN:<libpython's directory>`.
In a Python host (fmpy, pneucosim) Python is already initialised and the shim does nothing.

The result is tied to the Python installation that built it: the target needs the same
libpython at the same path, and the same standard library under PYTHONHOME.
"""
from __future__ import annotations

import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

from ..errors import BuildError

SHIM_NAME = "libpneucosim_pyhome.so"
PLATFORM_DIR = "binaries/linux64"

SHIM_SOURCE = r"""/* pneucosim pyhome shim: lets a pythonfmu FMU binary run in a non-Python FMI host. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdlib.h>

static const char python_home[] = "@HOME@";
static const char libpython_soname[] = "@SONAME@";
static const char libpython_path[] = "@PATH@";

__attribute__((constructor)) static void pneucosim_pyhome(void)
{
    /* A Python host (or an FMU loaded earlier) has initialised Python already: do nothing. */
    int (*initialized)(void) = (int (*)(void)) dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (initialized && initialized())
        return;
    setenv("PYTHONHOME", python_home, 0);  /* 0: a PYTHONHOME set by the user wins */
    /* libpython is a DT_NEEDED of the FMU binary, so it is loaded: promote it to RTLD_GLOBAL. */
    if (!dlopen(libpython_soname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL))
        dlopen(libpython_path, RTLD_NOW | RTLD_GLOBAL);
}
"""


@dataclass(frozen=True)
class Python:
    """The build interpreter as the standalone binary needs it."""

    home: str        # PYTHONHOME: base prefix (":" base exec prefix when they differ)
    library: Path    # the shared libpython file
    soname: str      # e.g. libpython3.11.so.1.0


def build_python() -> Python:
    """The running interpreter's home and shared libpython; BuildError when it has none."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        raise BuildError(f"standalone FMUs are built on Linux x86-64 only (this is {sys.platform} "
                         f"{platform.machine()}); build with standalone=False")
    cfg = sysconfig.get_config_var
    soname = cfg("INSTSONAME") or cfg("LDLIBRARY") or ""
    library = Path(cfg("LIBDIR") or ".").absolute() / soname  # not resolved: RUNPATH gets this folder
    if not cfg("Py_ENABLE_SHARED") or ".so" not in soname or not library.is_file():
        raise BuildError(f"standalone FMU needs a shared libpython, and this Python "
                         f"({sys.base_prefix}) has none (built without --enable-shared); "
                         f"use a Python built with --enable-shared or build with standalone=False")
    home = sys.base_prefix
    if sys.base_exec_prefix != sys.base_prefix:
        home += ":" + sys.base_exec_prefix
    return Python(home, library, soname)


def tool(name: str, hint: str) -> str:
    """Path of a command-line tool: in this interpreter's scripts folders first (venv, --user), then PATH."""
    folders = (sysconfig.get_path("scripts"), sysconfig.get_path("scripts", "posix_user"),
               str(Path(sys.executable).parent))
    for folder in folders:
        candidate = Path(folder) / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    found = shutil.which(name)
    if not found:
        raise BuildError(f"standalone FMU needs {name}, not found: {hint}, or build with standalone=False")
    return found


def compiler() -> list[str]:
    """The C compiler command: $CC, else cc, else gcc."""
    if os.environ.get("CC"):
        return shlex.split(os.environ["CC"])
    for name in ("cc", "gcc"):
        if shutil.which(name):
            return [shutil.which(name)]
    raise BuildError("standalone FMU needs a C compiler (cc/gcc not found): install gcc "
                     "(e.g. apt-get install gcc) or build with standalone=False")


def check() -> Python:
    """Raise BuildError naming what is missing; return the build interpreter when all is there."""
    python = build_python()
    compiler()
    tool("patchelf", "pip install patchelf")
    return python


def c_string(text: str) -> str:
    """Bytes of text as a C string-literal body (octal escapes: safe for any path)."""
    return "".join(f"\\{b:03o}" for b in os.fsencode(text))


def _run(cmd: list[str], what: str) -> str:
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"standalone FMU: {what} failed: cannot run {cmd[0]}: {exc.strerror}") from None
    if proc.returncode != 0:
        detail = (proc.stderr.strip().splitlines() or ["exit status %d" % proc.returncode])[-1]
        raise BuildError(f"standalone FMU: {what} failed: {detail}")
    return proc.stdout.strip()


def compile_shim(python: Python, out: Path) -> Path:
    """Compile the pyhome shim for `python` into out (a file path); returns out."""
    source = (SHIM_SOURCE.replace("@HOME@", c_string(python.home))
              .replace("@SONAME@", c_string(python.soname))
              .replace("@PATH@", c_string(str(python.library))))
    src = out.with_suffix(".c")
    src.write_text(source)
    _run(compiler() + ["-shared", "-fPIC", "-O2", "-Wall", f"-Wl,-soname,{SHIM_NAME}",
                       "-o", str(out), str(src), "-ldl"], "compiling the pyhome shim")
    return out


def patch_binary(binary: Path, python: Python) -> None:
    """Add the shim and libpython as DT_NEEDED of binary, RUNPATH $ORIGIN:<libpython's directory>."""
    patchelf = tool("patchelf", "pip install patchelf")
    found = _run([patchelf, "--print-soname", str(python.library)], "reading libpython's soname")
    if found != python.soname:
        raise BuildError(f"standalone FMU: {python.library} has soname {found!r}, expected {python.soname!r}")
    _run([patchelf, "--add-needed", python.soname, "--add-needed", SHIM_NAME,
          "--set-rpath", f"$ORIGIN:{python.library.parent}", str(binary)], "patchelf")


def standalone_binaries(fmu_files: dict[str, bytes], model_identifier: str, work: Path) -> dict[str, bytes]:
    """Replacement and new archive entries (arcname -> bytes) that make the linux64 binary standalone.

    fmu_files holds at least f"binaries/linux64/{model_identifier}.so"; work is a scratch folder.
    """
    python = check()
    arcname = f"{PLATFORM_DIR}/{model_identifier}.so"
    if arcname not in fmu_files:
        raise BuildError(f"standalone FMU: {arcname} is not in the FMU")
    work = Path(work)
    binary = work / f"{model_identifier}.so"
    binary.write_bytes(fmu_files[arcname])
    patch_binary(binary, python)
    shim = compile_shim(python, work / SHIM_NAME)
    return {arcname: binary.read_bytes(), f"{PLATFORM_DIR}/{SHIM_NAME}": shim.read_bytes()}
