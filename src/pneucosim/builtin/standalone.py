"""Make a pythonfmu FMU run in any FMI host, not only inside Python: the loader binaries.

Why: since pythonfmu 0.6.3 the FMU binary is not linked against libpython, so a C/C++ host fails
with `undefined symbol: _Py_NoneStruct` (or a segfault). It needs a libpython whose symbols are
global in the process *before* it is loaded (`_Py_NoneStruct` is a data symbol, relocated at load
time), and Python's extension modules (math, _ctypes, ...) need those global symbols too, while hosts
load FMUs with RTLD_LOCAL. Under a clean environment the embedded interpreter may also guess its home
wrong and abort the whole host process.

What: binaries/linux64/<id>.so becomes a small C library, the loader (loader/core.c with the hooks of
loader/linux64.c, compiled here with the system C compiler), that depends on no libpython. In
fmi2Instantiate it finds a CPython >= 3.10 with a shared libpython (in the search order written once in
loader/loader.h), checks that its standard library is really there, makes its libpython global, then
loads pythonfmu's own binary, kept unchanged beside it as <id>.pythonfmu.so, and forwards every fmi2
call to it. When no usable Python is found it logs one message and returns NULL: the host never
aborts because of the FMU. The same loader for Windows (loader/win64.c) is cross-compiled when the
mingw-w64 compiler is installed; otherwise pythonfmu's win64 binary is kept, with a warning. Both are
one portable core (loader/core.c) with platform hooks. How it works: docs/loader.md; what was tested: docs/tools.md.

In a Python host (fmpy, pneucosim) Python is already running: the loader only loads pythonfmu's
binary and passes the calls on, so the FMU behaves as a plain pythonfmu FMU there.
"""
from __future__ import annotations

import hashlib
import platform
import re
import subprocess
import sys
import sysconfig
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources as _resources
from pathlib import Path

from .. import fmu_src, toolchain
from ..errors import BuildError
from ..toolchain import MINGW, mingw
from . import ctable

LINUX_DIR = "binaries/linux64"
WIN_DIR = "binaries/win64"
REAL_SUFFIX = ".pythonfmu"           # pythonfmu's binary: <id>.pythonfmu.so / <id>.pythonfmu.dll
SETTING = "resources/python.txt"      # the user's choice of interpreter (read by the loader)
BUILD_RECORD = "resources/pneucosim_build_python.txt"  # the build interpreter (resolution step 3)
LOADER_SOURCES = ("core.c", "loader.h", "linux64.c", "win64.c", "fmi2_forward.h", "fmi2_guarded.h")
GUARD_SOURCES = ("guard.c", "guard.h", "fmi2_front.h")  # shared with the native FMUs, in fmu_src/c

SETTING_TEXT = """\
# Which Python runs this FMU's model code (read by the FMU's loader binary when it is instantiated).
#
# Write on a line of its own the path of a python executable (CPython 3.10 or newer, with a shared
# library: libpython3.X.so on Linux, python3X.dll on Windows) or of that library file itself, e.g.
#   /usr/bin/python3.12
#   /opt/python/lib/libpython3.12.so.1.0
#   C:\\Program Files\\Python312\\python.exe
# A bare name (python3.12) is looked for on PATH; a relative path is relative to this folder.
# Lines starting with # are ignored. The environment variable PNEUCOSIM_PYTHON, when set, wins over
# this file; a Python host (fmpy, pneucosim) always runs the FMU in its own interpreter.
# An interpreter chosen here that does not work is an error: the FMU then looks no further.
# With no setting the FMU uses the Python that built it if it is still there, else the first
# python3 / python3.X found on PATH and in /usr/local/bin, /usr/bin, /bin (see docs/loader.md).
"""


def loader_dir() -> Path:
    """The folder of the loaders' C sources (package data of pneucosim)."""
    return Path(str(_resources.files("pneucosim.builtin") / "loader"))


def guard_dir() -> Path:
    """The folder of the guard's C sources (fmu_src/c, package data of pneucosim.fmu_src)."""
    return Path(fmu_src.__file__).resolve().parent / "c"


def loader_hash() -> str:
    """SHA-256 over the loaders' and the guard's C sources: a cached standalone build is rebuilt when
    they change."""
    digest = hashlib.sha256()
    for folder, names in ((loader_dir(), LOADER_SOURCES), (guard_dir(), GUARD_SOURCES)):
        for name in names:
            digest.update(name.encode() + b"\0" + (folder / name).read_bytes() + b"\0")
    return digest.hexdigest()


@dataclass(frozen=True)
class Python:
    """An interpreter as the loader's build record describes it."""

    version: str       # e.g. 3.11
    libpython: Path    # the shared libpython file
    home: str          # PYTHONHOME: base prefix (":" base exec prefix when they differ)
    prefix: str        # sys.base_prefix
    stdlib: str        # sysconfig's stdlib folder (holds encodings/__init__.py)
    executable: str


def build_python() -> Python | None:
    """The running interpreter for the build record, or None when it has no shared libpython
    (the FMU then finds an interpreter on the target by itself)."""
    cfg = sysconfig.get_config_var
    for name in (cfg("INSTSONAME"), cfg("LDLIBRARY")):
        library = Path(cfg("LIBDIR") or ".").absolute() / (name or "")
        if name and ".so" in name and library.is_file():
            break
    else:
        return None
    home = sys.base_prefix
    if sys.base_exec_prefix != sys.base_prefix:
        home += ":" + sys.base_exec_prefix
    return Python(f"{sys.version_info[0]}.{sys.version_info[1]}", library, home, sys.base_prefix,
                  sysconfig.get_path("stdlib"), getattr(sys, "_base_executable", sys.executable))


def build_record(python: Python) -> str:
    """resources/pneucosim_build_python.txt: key=value lines the loader reads."""
    return ("# The Python that built this FMU, written by pneucosim. The FMU's loader uses it when\n"
            "# PNEUCOSIM_PYTHON and python.txt choose none and it still exists. Not meant to be edited:\n"
            "# choose an interpreter in python.txt instead.\n"
            f"version={python.version}\nlibpython={python.libpython}\nhome={python.home}\n"
            f"prefix={python.prefix}\nstdlib={python.stdlib}\nexecutable={python.executable}\n")


def compiler() -> list[str]:
    """The C compiler command (toolchain.compiler), refused in the words of a standalone build."""
    try:
        return toolchain.compiler()
    except BuildError:
        raise BuildError("standalone FMU needs a C compiler (cc/gcc not found): install gcc "
                         "(e.g. apt-get install gcc) or build with standalone=False") from None


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers (fmpy ships them)."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise BuildError(f"standalone FMU needs the FMI 2.0 headers, not found in {folder} "
                         f"(reinstall fmpy) or build with standalone=False")
    return folder


def check() -> list[str]:
    """Raise BuildError naming what is missing for the linux64 loader; return the C compiler command."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        raise BuildError(f"standalone FMUs are built on Linux x86-64 only (this is {sys.platform} "
                         f"{platform.machine()}); build with standalone=False")
    fmi_headers()
    return compiler()


def run_tool(cmd: list[str], what: str, label: str = "standalone FMU") -> str:
    """Run a compiler (or another build tool); BuildError "<label>: <what> failed: <its first error>"."""
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"{label}: {what} failed: cannot run {cmd[0]}: {exc.strerror}") from None
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines() or ["exit status %d" % proc.returncode]
        detail = next((line for line in lines if "error" in line), lines[-1])  # a compiler's first error
        raise BuildError(f"{label}: {what} failed: {detail}")
    return proc.stdout.strip()


def model_headers(model_description: bytes, folder: Path) -> Path:
    """Write the model's pc_variables.h (builtin/ctable.py) and pc_model_id.h (its model identifier and
    GUID, which fmi2Instantiate checks) into folder, from the FMU's completed modelDescription.xml."""
    root = ET.fromstring(model_description)
    identifier, guid = root.find("CoSimulation").get("modelIdentifier"), root.get("guid")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", identifier) or not re.fullmatch(r"[-{}A-Za-z0-9]+", guid):
        raise BuildError(f"standalone FMU: modelIdentifier {identifier!r} or guid {guid!r} cannot go into C")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "pc_variables.h").write_text(ctable.header(model_description))
    (folder / "pc_model_id.h").write_text(f"/* Generated by pneucosim: do not edit. */\n"
                                          f"#define PC_MODEL_IDENTIFIER \"{identifier}\"\n#define PC_GUID \"{guid}\"\n")
    return folder


def _includes(model: Path) -> list[str]:
    return [f"-I{fmi_headers()}", f"-I{loader_dir()}", f"-I{guard_dir()}", f"-I{model}"]


def compile_linux_loader(out: Path, model: Path) -> Path:
    """Compile loader/linux64.c with the guard into out (a file path) for the model whose headers are in
    model (model_headers); returns out."""
    run_tool(compiler() + ["-shared", "-fPIC", "-O2", "-Wall", "-s", "-fvisibility=hidden", *_includes(model),
                       "-o", str(out), str(loader_dir() / "linux64.c"), str(loader_dir() / "core.c"), str(guard_dir() / "guard.c"),
                       "-ldl", "-lpthread", "-lm"], "compiling the linux64 loader")
    return out


def compile_win_loader(out: Path, cc: str, model: Path) -> Path:
    """Cross-compile loader/win64.c with the portable core and the guard with mingw-w64 into out; returns
    out. Compiled with mingw's own C99 printf (the messages use %zu and %llu, which msvcrt.dll's lacks)."""
    run_tool([cc, "-shared", "-O2", "-Wall", "-s", "-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1", *_includes(model),
              "-o", str(out), str(loader_dir() / "win64.c"), str(loader_dir() / "core.c"), str(guard_dir() / "guard.c"),
              "-ladvapi32"], "compiling the win64 loader")
    return out


def standalone_binaries(fmu_files: dict[str, bytes], model_identifier: str, work: Path,
                        warn_win64: bool = True) -> dict[str, bytes]:
    """Replacement and new archive entries (arcname -> bytes) that make the FMU standalone.

    fmu_files holds at least f"binaries/linux64/{model_identifier}.so" and the completed
    modelDescription.xml (the loaders' variable table and GUID come from it); work is a scratch folder.
    The linux64 (and, with mingw-w64, the win64) binary becomes the loader; pythonfmu's binary is
    kept as <id>.pythonfmu.so (.dll); resources/python.txt (the user's setting, empty) and the build
    record are added. Without mingw-w64 the win64 binary stays pythonfmu's (a warning says so,
    unless warn_win64 is False).
    """
    check()
    work = Path(work)
    linux = f"{LINUX_DIR}/{model_identifier}.so"
    if linux not in fmu_files:
        raise BuildError(f"standalone FMU: {linux} is not in the FMU")
    model = model_headers(fmu_files["modelDescription.xml"], work / "pc_model")
    out = {f"{LINUX_DIR}/{model_identifier}{REAL_SUFFIX}.so": fmu_files[linux],
           linux: compile_linux_loader(work / f"{model_identifier}.so", model).read_bytes(),
           SETTING: SETTING_TEXT.encode()}
    python = build_python()
    if python is not None:
        out[BUILD_RECORD] = build_record(python).encode()
    win = f"{WIN_DIR}/{model_identifier}.dll"
    cc = mingw()
    if win in fmu_files and cc:
        out[f"{WIN_DIR}/{model_identifier}{REAL_SUFFIX}.dll"] = fmu_files[win]
        out[win] = compile_win_loader(work / f"{model_identifier}.dll", cc, model).read_bytes()
    elif win in fmu_files and warn_win64:
        warnings.warn(f"{model_identifier}: the win64 binary stays pythonfmu's own (it needs python3.dll "
                      f"on PATH on Windows): {MINGW} is not installed (apt-get install gcc-mingw-w64-x86-64)",
                      stacklevel=3)
    return out
