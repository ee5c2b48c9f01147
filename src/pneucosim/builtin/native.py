"""Native FMUs: the built-in models as FMI 2.0 or FMI 3.0 co-simulation FMUs written in C (fmu_src/c/);
PneumaticCylinder and SignalSource have Model Exchange too, in the same binary, in both versions (exchange.py).

They need nothing on the target but the C library: no Python, no execution tool. Each FMU holds
binaries/linux64/<id>.so (the C compiler of the other helpers), binaries/win64/<id>.dll when mingw-w64
is installed, its C sources in sources/ (listed in <SourceFiles>) for a tool to compile on
another platform, and documentation/index.html generated from its model description (documentation.py).

One truth: the C files restate fmu_src/cylinder.py, rig.py, smc.py and signal_math.py operation for operation
(tests/test_native_physics.py holds them equal bit for bit), and the model description comes from
the same Python class that pythonfmu packs: the same variables, value references, units, starts and
descriptions. The C variable table (pc_variables.h) is generated from that model description.

A build is cached like the pythonfmu FMUs' (build.py): out_dir/<id>.fmu with <id>.fmu.json, rebuilt
when the sources, the recipe or the platforms the machine can build for change.

FMI 3.0 (fmi=3): the same model files and physics with fmi3_wrapper.c instead of fmi2_wrapper.c, the
model description made from the FMI 2.0 one (description3.py), binaries/x86_64-linux and
x86_64-windows, and sources/buildDescription.xml instead of <SourceFiles>. The stamp says "fmi": 3.
"""
from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from filelock import FileLock

from ..errors import BuildError
from ..files import write_text
from . import ctable, description3, documentation, exchange, standalone
from .build import BUILTIN, FMU_SRC, complete_model_description
from .stamps import read_stamp

C_DIR = FMU_SRC / "c"
RECIPE = "native-2"  # bump when the packing below changes (2: documentation/index.html)
GENERATION_TOOL = "pneucosim native C"
COMMON = {2: ("fmi2_wrapper.c", "guard.c", "instance.c", "fmu_state.c", "pymath.c"),  # the front end first
          3: ("fmi3_wrapper.c", "guard.c", "instance.c", "fmu_state.c", "pymath.c")}
HEADERS = {2: ("guard.h", "fmu_state.h", "model.h", "pymath.h", "fmi2_front.h"),
           3: ("guard.h", "fmu_state.h", "model.h", "pymath.h")}
MODEL_FILES = {  # model -> its own C file, its physics files, the physics' headers
    "PneumaticCylinder": ("pneumatic_cylinder.c", ("cylinder.c",), ("cylinder.h", "plant.h")),
    "SlidingModeController": ("sliding_mode_controller.c", ("smc.c",), ("smc.h",)),
    "SignalSource": ("signal_source.c", ("signal_math.c",), ("signal_math.h",)),
    "PneumaticRig": ("pneumatic_rig.c", ("rig.c", "cylinder.c"), ("rig.h", "cylinder.h", "plant.h")),  # rig.c uses cylinder.c's
}
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),  # the front end's only
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}  # binaries/<folder>
FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra", "-std=c99"]


def c_files(name: str, fmi: int = 2) -> list[str]:
    """The .c files compiled into the model's binary (the <SourceFiles> of its description)."""
    model, physics, _headers = MODEL_FILES[name]
    return [*COMMON[fmi], model, *physics]


def headers(name: str, fmi: int = 2) -> list[str]:
    """The headers the model's .c files include (beside the generated ones and FMI's)."""
    return [*HEADERS[fmi], *MODEL_FILES[name][2]]


def _slave(name: str):
    """An instance of the model's pythonfmu class, as pythonfmu's builder makes one."""
    path = FMU_SRC / BUILTIN[name].script
    sys.path.insert(0, str(FMU_SRC))
    try:
        spec = importlib.util.spec_from_file_location(f"pneucosim_native_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return getattr(module, name)(instance_name="native-build")
    finally:
        sys.path.remove(str(FMU_SRC))


def source_hash(name: str, fmi: int = 2) -> str:
    """SHA-256 over the recipe, the C sources and the Python files that define the variables."""
    digest = hashlib.sha256(RECIPE.encode() + b"|" + (b"fmi3|" if fmi == 3 else b""))
    files = [C_DIR / f for f in (*c_files(name, fmi), *headers(name, fmi))] + BUILTIN[name].sources()
    files += [Path(description3.__file__)] if fmi == 3 else []
    files += [Path(documentation.__file__), Path(__file__).with_name("build.py"),  # the page; UNITS, MINIMA
              Path(exchange.__file__), Path(ctable.__file__)]
    for path in files:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def model_description(name: str, digest: str, fmi: int = 2) -> bytes:
    """The model description: pythonfmu's, completed as for the pythonfmu FMUs, for a C binary; for
    with Model Exchange where the model has it (exchange.py; FMI 3.0: made from this by description3.py)."""
    slave = _slave(name)
    xml = ET.tostring(slave.to_xml({"needsExecutionTool": False}), encoding="UTF-8", xml_declaration=True)
    root = ET.fromstring(complete_model_description(xml, digest))
    root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "pneucosim-native:" + digest))
    root.set("generationTool", GENERATION_TOOL)
    cosim = root.find("CoSimulation")
    cosim.set("needsExecutionTool", "false")
    cosim.set("canNotUseMemoryManagementFunctions", "true")
    cosim.set("canGetAndSetFMUstate", "true")  # fmu_state.c
    cosim.set("canSerializeFMUstate", "true")
    sources = ET.SubElement(cosim, "SourceFiles")
    for file in c_files(name):
        ET.SubElement(sources, "File", name=file)
    exchange.add(root, name, c_files(name), fmi)  # Model Exchange beside co-simulation, for the models that have it
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def sources(name: str, xml: bytes, fmi: int = 2, token: str | None = None) -> dict[str, bytes]:
    """sources/ of the FMU: the C files, the generated headers and the FMI headers. xml is the FMI 2.0
    description (the variable table); FMI 3.0 builds give their instantiation token."""
    root = ET.fromstring(xml)
    files = {f: (C_DIR / f).read_bytes() for f in (*c_files(name, fmi), *headers(name, fmi))}
    files["pc_variables.h"] = ctable.header(xml).encode()
    files["pc_model_id.h"] = (f"/* Generated by pneucosim: do not edit. */\n#define PC_MODEL_IDENTIFIER \"{name}\"\n"
                              f"#define PC_GUID \"{token or root.get('guid')}\"\n").encode()
    fmi_dir = standalone.fmi_headers()
    files.update({f: (fmi_dir / f).read_bytes() for f in FMI_HEADERS[fmi]})
    if fmi == 3:
        files["buildDescription.xml"] = description3.build_description(name, c_files(name, 3), "-ffp-contract=off")
    return files


def _compile(cmd: list[str], what: str) -> None:
    standalone.run_tool(cmd, what, "native FMU")


def binaries(name: str, src: Path, work: Path, fmi: int = 2) -> dict[str, bytes]:
    """binaries/linux64/<id>.so and, with mingw-w64, binaries/win64/<id>.dll, compiled from src
    (FMI 3.0: binaries/x86_64-linux and x86_64-windows)."""
    files = [str(src / f) for f in c_files(name, fmi)]
    linux_dir, windows_dir = PLATFORMS[fmi]
    linux = work / f"{name}.so"
    _compile(standalone.compiler() + ["-shared", "-fPIC", "-fvisibility=hidden", "-s", *FLAGS, f"-I{src}",
                                      "-o", str(linux), *files, "-lm"], f"compiling {name} for {linux_dir}")
    out = {f"binaries/{linux_dir}/{name}.so": linux.read_bytes()}
    mingw = standalone.mingw()
    if mingw:
        dll = work / f"{name}.dll"
        _compile([mingw, "-shared", "-s", "-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1", *FLAGS, f"-I{src}", "-o", str(dll), *files],
                 f"compiling {name} for {windows_dir}")
        out[f"binaries/{windows_dir}/{name}.dll"] = dll.read_bytes()
    return out


def platforms(fmi: int = 2) -> list[str]:
    """The platforms this machine builds native binaries for (part of the cache key)."""
    linux_dir, windows_dir = PLATFORMS[fmi]
    return [linux_dir] + ([windows_dir] if standalone.mingw() else [])


def check() -> None:
    """Raise BuildError naming what is missing for a native build."""
    if sys.platform != "linux":
        raise BuildError(f"native FMUs are built on Linux only (this is {sys.platform}); "
                         f"use the pythonfmu FMUs (fmu_kind: python)")
    standalone.fmi_headers()
    standalone.compiler()


def build(name: str, out_dir: Path, fmi: int = 2) -> Path:
    """Build one native FMU into out_dir/<name>.fmu (atomically) and return its path."""
    check()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = source_hash(name, fmi)
    xml = model_description(name, digest, fmi)
    token = "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "pneucosim-native-fmi3:" + digest) if fmi == 3 else None
    with tempfile.TemporaryDirectory(prefix="pneucosim-native-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        files = sources(name, xml, fmi, token)
        for file, data in files.items():
            (src / file).write_bytes(data)
        description = description3.from_fmi2(xml, token) if fmi == 3 else xml
        archive = {"modelDescription.xml": description, "documentation/index.html": documentation.index_html(description),
                   **binaries(name, src, Path(tmp), fmi),
                   **{f"sources/{f}": data for f, data in sorted(files.items())}}
        staged = out_dir / f".{name}.fmu.native.tmp"
        try:
            with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as z:
                for arcname, data in archive.items():
                    item = zipfile.ZipInfo(arcname, (2024, 1, 1, 0, 0, 0))
                    item.external_attr = (0o755 if arcname.startswith("binaries/") else 0o644) << 16
                    z.writestr(item, data, zipfile.ZIP_DEFLATED)
            os.replace(staged, out_dir / f"{name}.fmu")
        finally:
            staged.unlink(missing_ok=True)
    stamp = {"kind": "native", "source_hash": digest, "platforms": platforms(fmi), **({"fmi": 3} if fmi == 3 else {})}
    write_text(out_dir / f"{name}.fmu.json", json.dumps(stamp) + "\n")
    return out_dir / f"{name}.fmu"


def is_current(stamp: dict, name: str, fmi: int = 2) -> bool:
    """Whether a build's stamp matches today's sources and platforms (of that FMI version)."""
    return stamp.get("kind") == "native" and stamp.get("fmi", 2) == fmi \
        and stamp.get("source_hash") == source_hash(name, fmi) and stamp.get("platforms") == platforms(fmi)


def ensure_built(name: str, out_dir: Path, fmi: int = 2) -> Path:
    """out_dir/<name>.fmu, built first when missing or stale (a lock file serialises builds)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(str(out_dir / ".lock")):
        fmu = out_dir / f"{name}.fmu"
        try:
            current = is_current(read_stamp(out_dir, name), name, fmi)
        except AttributeError:
            current = False
        return fmu if current and fmu.exists() else build(name, out_dir, fmi)
