"""Locate, build and cache the built-in FMUs.

The built-in models live in fmu_src/ and are packed with pythonfmu. A built FMU is reused while a
hash of its sources (and of the build recipe) is unchanged, so `pneucosim run` can build on demand and
a new user never builds by hand. The post-processing step completes what pythonfmu 0.7.0 leaves out
of modelDescription.xml: ModelStructure/InitialUnknowns, output dependencies, unit definitions and a
GUID derived from the sources; it refuses a Real without a unit, and adds documentation/index.html
(documentation.py), generated from the completed description. A standalone build (the default) also replaces the binaries by loaders
that find a CPython on the target by themselves, so the FMU runs in non-Python FMI hosts (see
standalone.py and docs/loader.md).
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import uuid
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from filelock import FileLock

from .. import fmu_src
from ..errors import BuildError
from ..files import cache_dir, write_text
from . import documentation
from . import standalone as standalone_binary
from .stamps import read_stamp

FMU_SRC = Path(fmu_src.__file__).resolve().parent
RECIPE_VERSION = "6"  # bump when the recipe changes (3: the loader binaries, 4: MINIMA, 5: needsExecutionTool,
#                     6: documentation/index.html, a unit on every Real)


@dataclass(frozen=True)
class Model:
    """A built-in model: the slave script and the plain modules it imports."""

    name: str
    script: str
    modules: tuple[str, ...]

    def sources(self) -> list[Path]:
        return [FMU_SRC / self.script] + [FMU_SRC / m for m in self.modules]


BUILTIN = {
    m.name: m for m in (
        Model("PneumaticCylinder", "pneumatic_cylinder.py", ("cylinder.py", "fmi_support.py")),
        Model("SlidingModeController", "sliding_mode_controller.py", ("smc.py", "fmi_support.py")),
        Model("SignalSource", "signal_source.py", ("signal_math.py", "fmi_support.py")),
        Model("PneumaticRig", "pneumatic_rig.py", ("rig.py", "cylinder.py", "fmi_support.py")),
    )
}

MINIMA = {  # model -> Real parameter -> its least value, declared as min="..." (the FMU checks it too)
    "PneumaticCylinder": {"dead_time": "0", "y_quantum": "0", "v_quantum": "0", "u_quantum": "0"},
    "SlidingModeController": {"loop_delay": "0", "u_max": "0"},
    "PneumaticRig": {"dead_time": "0", "y_quantum": "0", "v_quantum": "0"},
}

UNITS = {  # unit name -> BaseUnit attributes (SI exponents and factor); "1": no physical unit (docs/model.md#units)
    "mm": {"m": "1", "factor": "0.001"},
    "mm/s": {"m": "1", "s": "-1", "factor": "0.001"},
    "kg": {"kg": "1"},
    "s": {"s": "1"},
    "1/s": {"s": "-1"},
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "1/s2": {"s": "-2"},
    "mm/s2": {"m": "1", "s": "-2", "factor": "0.001"},
    "mN": {"kg": "1", "m": "1", "s": "-2", "factor": "0.001"},
    "s/mm": {"m": "-1", "s": "1", "factor": "1000"},
    "1/mm": {"m": "-1", "factor": "1000"},
    "1": {},
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "m/s2": {"m": "1", "s": "-2"},
    "Pa/s": {"kg": "1", "m": "-1", "s": "-3"},
    "m3": {"m": "3"},
    "Pa": {"kg": "1", "m": "-1", "s": "-2"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "N/m": {"kg": "1", "s": "-2"},
    "N.s/m": {"kg": "1", "s": "-1"},
    "Hz": {"s": "-1"},
    "K": {"K": "1"},
    "J/(kg.K)": {"m": "2", "s": "-2", "K": "-1"},
    "kg/m3": {"kg": "1", "m": "-3"},
    "m3/(s.Pa)": {"kg": "-1", "m": "4", "s": "1"},
}


def default_fmu_dir() -> Path:
    """$PNEUCOSIM_FMU_DIR, else fmus/ in the user cache folder (files.cache_dir()): a run writes nothing
    into the folder it is started from."""
    return Path(os.environ.get("PNEUCOSIM_FMU_DIR") or cache_dir() / "fmus")


def source_hash(model: Model) -> str:
    """SHA-256 over the model's sources, the pythonfmu version, the recipe version and the
    documentation's generator."""
    import pythonfmu

    digest = hashlib.sha256(f"{RECIPE_VERSION}|{pythonfmu.__version__}|".encode())
    for path in [*model.sources(), Path(documentation.__file__)]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def file_hash(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build(name: str, out_dir: Path | None = None, standalone: bool = True, warn_win64: bool = True) -> Path:
    """Build one built-in model into out_dir/<name>.fmu (atomically) and return its path.

    standalone: replace the binaries by the loaders, so the FMU runs in non-Python FMI hosts with
    any CPython >= 3.10 on the target (needs Linux x86-64, a C compiler and fmpy's FMI headers;
    BuildError naming what is missing; the win64 loader also needs mingw-w64, else pythonfmu's
    win64 binary is kept, with a warning unless warn_win64 is False). In Python hosts the loader
    only passes the calls on.
    """
    model = BUILTIN[name]
    out_dir = Path(out_dir or default_fmu_dir())
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = source_hash(model)
    if standalone:
        standalone_binary.check()
    with tempfile.TemporaryDirectory(prefix="pneucosim-build-") as tmp:
        # needsExecutionTool="false": the FMU carries its model; it needs a CPython runtime, as a C FMU
        # needs its C library, not a tool that it talks to (docs/fmu-kinds.md; PyFMI refuses "true")
        cmd = [sys.executable, "-m", "pythonfmu", "build", "--no-external-tool", "-f", str(FMU_SRC / model.script),
               "-d", tmp, *map(str, model.sources()[1:])]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        raw = Path(tmp) / f"{name}.fmu"
        if proc.returncode != 0 or not raw.exists():
            raise BuildError(f"{name}: pythonfmu build failed: {proc.stderr.strip().splitlines()[-1:]}")
        staged = out_dir / f".{name}.fmu.tmp"
        try:
            _rewrite(raw, staged, digest, name if standalone else None, Path(tmp), warn_win64)
            os.replace(staged, out_dir / f"{name}.fmu")
        finally:
            staged.unlink(missing_ok=True)
    with zipfile.ZipFile(out_dir / f"{name}.fmu") as z:
        stamp = _stamp(digest, standalone, z.namelist(), name)
    write_text(out_dir / f"{name}.fmu.json", json.dumps(stamp) + "\n")
    return out_dir / f"{name}.fmu"


def _stamp(digest: str, standalone: bool, names: list[str], model_identifier: str) -> dict:
    """What a build depends on: the sources, and for a standalone build the loaders' sources.

    The build interpreter is recorded for information (and inside the FMU, as the loader's third
    choice), but the FMU is not tied to it: any CPython >= 3.10 runs it, so running pneucosim with
    another Python does not make a cached build stale.
    """
    python = standalone_binary.build_python() if standalone else None
    real_dll = f"{standalone_binary.WIN_DIR}/{model_identifier}{standalone_binary.REAL_SUFFIX}.dll"
    return {"source_hash": digest, "standalone": standalone, "toolchain": toolchain(),
            "loader_hash": standalone_binary.loader_hash() if standalone else None,
            "win64": ("loader" if real_dll in names else "pythonfmu") if standalone else "pythonfmu",
            "build_python": None if python is None else {"executable": python.executable,
                                                         "home": python.home,
                                                         "libpython": str(python.libpython)}}


def toolchain() -> dict:
    """What a standalone build finds on this machine: a C compiler (the linux64 loader) and mingw-w64
    (the win64 loader). Part of the cache key: a build is stale once either appears or goes."""
    try:
        standalone_binary.check()
        cc = True
    except BuildError:
        cc = False
    return {"cc": cc, "mingw": standalone_binary.mingw() is not None}


def is_current(stamp: dict, model: Model, standalone: bool | None) -> bool:
    """Whether a pythonfmu build's stamp matches today's sources (and, unless None, that kind of build)
    and, for a build that could use them, the toolchain found now (toolchain())."""
    if stamp.get("source_hash") != source_hash(model):
        return False
    if standalone is not None and stamp.get("standalone") != standalone:
        return False
    if standalone is not False and stamp.get("toolchain") != toolchain():
        return False
    return not stamp.get("standalone") or stamp.get("loader_hash") == standalone_binary.loader_hash()


def _build_on_demand(name: str, out_dir: Path, standalone: bool | None) -> Path:
    """build(); with standalone None, standalone when possible, else Python-only with a warning.

    Only a build asked for explicitly (standalone True, e.g. `pneucosim build`) warns about a win64
    binary left as pythonfmu's: pneucosim's own runs need no win64 binary.
    """
    explicit = standalone is not None
    if standalone is None:
        try:
            standalone_binary.check()
            standalone = True
        except BuildError as exc:
            warnings.warn(f"{name}: building an FMU for Python hosts only: {exc}", stacklevel=3)
            standalone = False
    return build(name, out_dir, standalone, warn_win64=explicit)


def ensure_built(name: str, out_dir: Path | None = None, standalone: bool | None = None) -> Path:
    """Path of the built-in FMU, building it first when missing or when its sources changed.

    standalone None (on-demand builds, e.g. `pneucosim run`) accepts either kind of build and
    builds a standalone one when the machine can, else one for Python hosts with a warning;
    True or False requires that kind. Safe to call from several processes at once (a lock file
    serialises the builds; filelock: the same on every platform).
    """
    out_dir = Path(out_dir or default_fmu_dir())
    out_dir.mkdir(parents=True, exist_ok=True)
    with FileLock(str(out_dir / ".lock")):
        fmu = out_dir / f"{name}.fmu"
        try:
            current = is_current(read_stamp(out_dir, name), BUILTIN[name], standalone)
        except (KeyError, AttributeError):
            current = False
        return fmu if current and fmu.exists() else _build_on_demand(name, out_dir, standalone)


def _rewrite(src: Path, dst: Path, digest: str, standalone_id: str | None = None,
             work: Path | None = None, warn_win64: bool = True) -> None:
    """Copy the FMU archive, replacing modelDescription.xml by its completed form.

    With standalone_id (the model identifier) the binaries become the loaders and pythonfmu's
    binaries, python.txt and the build record are added (work: a scratch folder).
    """
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        files = {item.filename: zin.read(item.filename) for item in zin.infolist()}
        files["modelDescription.xml"] = complete_model_description(files["modelDescription.xml"], digest)
        extra = {} if standalone_id is None else \
            standalone_binary.standalone_binaries(files, standalone_id, work, warn_win64)
        extra["documentation/index.html"] = documentation.index_html(files["modelDescription.xml"])
        for item in zin.infolist():
            zout.writestr(item, extra.pop(item.filename, files[item.filename]))
        for arcname, data in extra.items():  # new files: pythonfmu's binaries, python.txt, the record
            item = zipfile.ZipInfo(arcname, zin.getinfo("modelDescription.xml").date_time)
            item.external_attr = (0o755 if arcname.startswith("binaries/") else 0o644) << 16
            zout.writestr(item, data, zipfile.ZIP_DEFLATED)


def complete_model_description(xml: bytes, digest: str) -> bytes:
    """Add what FMI 2.0 requires and pythonfmu 0.7.0 omits; returns the new XML."""
    root = ET.fromstring(xml)
    root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "pneucosim:" + digest))
    minima = MINIMA.get(root.get("modelName"), {})
    for variable in root.find("ModelVariables").findall("ScalarVariable"):
        if variable.get("name") in minima:
            variable.find("Real").set("min", minima[variable.get("name")])
    variables = root.find("ModelVariables").findall("ScalarVariable")
    bare = [v.get("name") for v in variables if v[0].tag == "Real" and not v[0].get("unit")]
    if bare:
        raise BuildError(f"{root.get('modelName')}: every Real needs a unit (\"1\": none), not given for {bare}")
    used = sorted({r.get("unit") for v in variables for r in v if r.get("unit")})
    if used:
        units = ET.Element("UnitDefinitions")
        for name in used:
            ET.SubElement(ET.SubElement(units, "Unit", name=name), "BaseUnit", UNITS[name])
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
    root.remove(root.find("ModelStructure"))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [i for i, v in enumerate(variables, 1) if v.get("causality") == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for i in outputs:  # no direct feedthrough: outputs change only in doStep
            ET.SubElement(node, "Unknown", index=str(i), dependencies="")
        node = ET.SubElement(structure, "InitialUnknowns")
        for i in outputs:
            ET.SubElement(node, "Unknown", index=str(i))
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _aliases():
    from ..fmu_src.signal_math import INTERPOLATIONS, KINDS
    from ..fmu_src.smc import LAWS
    return {"SlidingModeController": {"law": LAWS},
            "SignalSource": {"kind": KINDS, "interpolation": INTERPOLATIONS}}


ALIASES = _aliases()  # model name -> variable -> {name: value}, so a scenario can say `law: sat`
