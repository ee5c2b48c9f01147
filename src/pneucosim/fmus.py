"""Locate, build and cache the built-in FMUs.

The built-in models live in fmu_src/ and are packed with pythonfmu. A built FMU is reused while a
hash of its sources (and of the build recipe) is unchanged, so `pneucosim run` can build on demand and
a new user never builds by hand. The post-processing step completes what pythonfmu 0.7.0 leaves out
of modelDescription.xml: ModelStructure/InitialUnknowns, output dependencies, unit definitions and a
GUID derived from the sources.
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from . import fmu_src
from .errors import BuildError, FMUNotFoundError

FMU_SRC = Path(fmu_src.__file__).resolve().parent
RECIPE_VERSION = "1"  # bump when the post-processing below changes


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
    )
}

UNITS = {  # unit name -> BaseUnit attributes (SI exponents and factor)
    "mm": {"m": "1", "factor": "0.001"},
    "mm/s": {"m": "1", "s": "-1", "factor": "0.001"},
    "kg": {"kg": "1"},
    "s": {"s": "1"},
    "1/s": {"s": "-1"},
    "1/s2": {"s": "-2"},
}


def default_fmu_dir() -> Path:
    """build/fmus under the current directory, or $PNEUCOSIM_FMU_DIR."""
    return Path(os.environ.get("PNEUCOSIM_FMU_DIR", "build/fmus"))


def source_hash(model: Model) -> str:
    """SHA-256 over the model's sources, the pythonfmu version and the recipe version."""
    import pythonfmu

    digest = hashlib.sha256(f"{RECIPE_VERSION}|{pythonfmu.__version__}|".encode())
    for path in model.sources():
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def file_hash(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def build(name: str, out_dir: Path | None = None) -> Path:
    """Build one built-in model into out_dir/<name>.fmu (atomically) and return its path."""
    model = BUILTIN[name]
    out_dir = Path(out_dir or default_fmu_dir())
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = source_hash(model)
    with tempfile.TemporaryDirectory(prefix="pneucosim-build-") as tmp:
        cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(FMU_SRC / model.script),
               "-d", tmp, *map(str, model.sources()[1:])]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
        raw = Path(tmp) / f"{name}.fmu"
        if proc.returncode != 0 or not raw.exists():
            raise BuildError(f"{name}: pythonfmu build failed: {proc.stderr.strip().splitlines()[-1:]}")
        staged = out_dir / f".{name}.fmu.tmp"
        _rewrite(raw, staged, digest)
        os.replace(staged, out_dir / f"{name}.fmu")
    (out_dir / f"{name}.fmu.json").write_text(json.dumps({"source_hash": digest}) + "\n")
    return out_dir / f"{name}.fmu"


def ensure_built(name: str, out_dir: Path | None = None) -> Path:
    """Path of the built-in FMU, building it first when missing or when its sources changed.

    Safe to call from several processes at once (a lock file serialises the builds).
    """
    out_dir = Path(out_dir or default_fmu_dir())
    out_dir.mkdir(parents=True, exist_ok=True)
    with open(out_dir / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        fmu, stamp = out_dir / f"{name}.fmu", out_dir / f"{name}.fmu.json"
        try:
            current = json.loads(stamp.read_text())["source_hash"] == source_hash(BUILTIN[name])
        except (OSError, ValueError, KeyError):
            current = False
        return fmu if current and fmu.exists() else build(name, out_dir)


def build_all(out_dir: Path | None = None, force: bool = False) -> list[Path]:
    """Build every built-in model (only the stale ones unless force)."""
    return [build(n, out_dir) if force else ensure_built(n, out_dir) for n in BUILTIN]


def resolve(ref: str, base_dir: Path | None = None, fmu_dir: Path | None = None) -> Path:
    """Turn an `fmu:` entry (a built-in name or a path to an .fmu file) into a file path."""
    if ref in BUILTIN:
        return ensure_built(ref, fmu_dir)
    path = Path(ref).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise FMUNotFoundError(f"fmu '{ref}': not a built-in model ({', '.join(BUILTIN)}) "
                               f"and no such file: {path}")
    return path


def _rewrite(src: Path, dst: Path, digest: str) -> None:
    """Copy the FMU archive, replacing modelDescription.xml by its completed form."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, digest)
            zout.writestr(item, data)


def complete_model_description(xml: bytes, digest: str) -> bytes:
    """Add what FMI 2.0 requires and pythonfmu 0.7.0 omits; returns the new XML."""
    root = ET.fromstring(xml)
    root.set("guid", "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "pneucosim:" + digest))
    variables = root.find("ModelVariables").findall("ScalarVariable")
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
    from .fmu_src.smc import LAWS
    return {"SlidingModeController": {"law": LAWS}}


ALIASES = _aliases()  # model name -> variable -> {name: value}, so a scenario can say `law: sat`
