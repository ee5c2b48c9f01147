"""The misuse fuzzer's calls made under wine, into the win64 loader (tests/support/c_host/win_misuse_host.c).

No Windows CPython can run here, so the win64 loader's guard is fuzzed in front of a stand-in for
pythonfmu's DLL (c_host/fake_pythonfmu.c: a model that keeps its values, whose steps succeed, and
that aborts on every call the guard must not let through) and of a python340.dll that says a Python
runs in the process (c_host/fake_python.c). Remote gives fmi2.Host the same functions as ctypes:
each call's arguments go as one line to the host, which answers with the log messages, the output
arguments and the result. A host that dies ends the fuzzing child too (exit 70), so run.py
blames the sequence as for any crash.
"""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
from functools import partial
from pathlib import Path

from pneucosim.builtin import standalone

C_HOST = Path(__file__).resolve().parents[1] / "c_host"
ARRAYS = {ctypes.c_uint: "u", ctypes.c_double: "d", ctypes.c_int: "i", ctypes.c_char_p: "s", ctypes.c_char: "c"}
SCALARS = {ctypes.c_void_p: "p", ctypes.c_size_t: "z", ctypes.c_double: "d", ctypes.c_int: "i", ctypes.c_char_p: "s"}
NO_COMPONENT = ("fmi2Instantiate", "fmi2GetTypesPlatform", "fmi2GetVersion")


def windows_path(path) -> str:
    return "Z:" + str(Path(path).absolute()).replace("/", "\\")


def windows_uri(path) -> bytes:
    return ("file:///" + windows_path(path).replace("\\", "/")).encode()


def encode(arg, component: bool) -> str:
    """One argument as win_misuse_host.c reads it."""
    if arg is None:
        return "N"
    if isinstance(arg, ctypes.Array):
        kind = ARRAYS[arg._type_]
        items = [] if kind == "c" else [("N" if v is None else v.hex()) if kind == "s" else repr(v) for v in arg]
        return f"A{kind}{len(arg)}:" + ",".join(items)
    if type(arg).__name__ == "CArgObject":
        target = arg._obj
        return ("K1" if target.logger else "K0") if hasattr(target, "logger") else "&" + SCALARS[type(target)]
    if isinstance(arg, bytes):
        return "s" + arg.hex()
    if isinstance(arg, float):
        return "d" + repr(arg)
    if component:
        return f"c{arg:x}"
    return f"i{arg}" if abs(arg) < 2**40 else "P0"  # a pointer value (a scratch buffer there)


def write_back(arg, values: str):
    """Copy an output argument's values from the host into the ctypes object it stands for."""
    items = values.split(",") if values else []
    if isinstance(arg, ctypes.Array) and ARRAYS[arg._type_] in "uid":
        convert = float if arg._type_ is ctypes.c_double else int
        for i, item in enumerate(items[:len(arg)]):
            arg[i] = convert(item)
    elif type(arg).__name__ == "CArgObject" and type(arg._obj) in (ctypes.c_double, ctypes.c_int):
        arg._obj.value = (float if type(arg._obj) is ctypes.c_double else int)(items[0])


class Remote:
    """The wine host process; functions() gives its fmi2 functions as callables."""

    def __init__(self, config: dict, messages: list):
        self.messages = messages
        self.proc = subprocess.Popen([config["wine"], config["exe"], config["dll"], *config["preload"]],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=config["env"])
        if self.proc.stdout.readline() != b"ready\n":
            self.died()

    def functions(self, names) -> dict:
        return {name: partial(self.call, name) for name in names}

    def died(self):
        code = self.proc.wait()
        print(f"misuse: the wine host died (exit status {code})", file=sys.stderr, flush=True)
        os._exit(70)

    def call(self, name, *args):
        words = [encode(a, i == 0 and name not in NO_COMPONENT) for i, a in enumerate(args)]
        self.proc.stdin.write(" ".join([name, *words]).encode() + b"\n")
        self.proc.stdin.flush()
        while True:
            line = self.proc.stdout.readline()
            if not line:
                self.died()
            kind, _, rest = line.decode().rstrip("\n").partition(" ")
            if kind == "M":
                status, _, text = rest.partition(" ")
                self.messages.append((int(status), bytes.fromhex(text).decode("utf-8", "replace")))
            elif kind == "O":
                index, _, values = rest.partition(" ")
                write_back(args[int(index)], values)
            elif kind == "R":
                if name == "fmi2Instantiate":
                    return int(rest, 16) or None
                if name in NO_COMPONENT:
                    return bytes.fromhex(rest[1:])
                return None if rest == "-" else int(rest)


WINE = next((w for w in (shutil.which("wine64"), "/usr/lib/wine/wine64", shutil.which("wine"))
             if w and os.access(w, os.X_OK)), None)


def _compile(flags: list, source: str, out: Path, *includes):
    proc = subprocess.run([standalone.mingw(), "-O2", "-Wall", *flags, *(f"-I{i}" for i in includes),
                           f"-I{standalone.fmi_headers()}", "-o", str(out), str(C_HOST / source)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def build_host(work: Path, env: dict) -> dict:
    """Compile the host into work and start wine once (a fresh prefix takes seconds); the part of
    Remote's configuration that all binaries share."""
    work.mkdir(parents=True, exist_ok=True)
    _compile(["-D__USE_MINGW_ANSI_STDIO=1"], "win_misuse_host.c", work / "win_misuse_host.exe")
    subprocess.run([WINE, str(work / "win_misuse_host.exe")], env=env, capture_output=True, timeout=300)
    return {"wine": WINE, "exe": str(work / "win_misuse_host.exe"), "env": env}


def prepare(work: Path, unzipped: Path, name: str, loader: bool, host: dict) -> dict:
    """A copy of the FMU's win64 binary in work (with loader, beside the stand-ins for pythonfmu's DLL
    and for a Python); returns Remote's configuration for it."""
    work.mkdir(parents=True, exist_ok=True)
    if loader:
        model = standalone.model_headers((unzipped / "modelDescription.xml").read_bytes(), work / "model")
        _compile(["-shared"], "fake_python.c", work / "python340.dll")
        _compile(["-shared"], "fake_python.c", work / "python3.dll")
        _compile(["-shared"], "fake_pythonfmu.c", work / f"{name}.pythonfmu.dll", standalone.guard_dir(), model)
    shutil.copy(unzipped / "binaries" / "win64" / f"{name}.dll", work / f"{name}.dll")
    return {**host, "dll": windows_path(work / f"{name}.dll"),
            "preload": [windows_path(work / "python340.dll")] if loader else []}
