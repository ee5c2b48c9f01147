"""Which kind of FMU a built-in model name becomes, and where it is built.

Two kinds hold the same variables and give the same results bit for bit:

    native   C (builtin/native.py): needs nothing on the target, about 20x faster per step
    python   pythonfmu (builtin/build.py): the model's Python runs in an embedded CPython

A scenario chooses with master.fmu_kind (the whole run) or fmus.<name>.kind (one instance):

    auto     a current build of either kind in the FMU folder, else native where this machine can build
             it (Linux with a C compiler), else python. The default: a folder that the user filled
             (`pneucosim build --out DIR`, then --fmu-dir DIR) is used as it is, and a fresh machine gets
             the faster kind. In the user cache (no --fmu-dir, no $PNEUCOSIM_FMU_DIR) auto is always the
             preferred kind: a slower build found there is never taken for it.
    native, python
             that kind: the folder's own build if it is of that kind and current, else the build in
             the folder's subfolder native/ or python/ (made on demand), so two kinds never overwrite
             each other.

and the FMI version with master.fmi_version or fmus.<name>.fmi_version:

    auto     the version of the folder's current build (as kind auto), else FMI 2.0
    2, 3     that version; FMI 3.0 FMUs are native only (kind auto becomes native). A folder whose
             build is of another version keeps it: the other one goes to the subfolder native-fmi3/
             (or native/, python/ for FMI 2.0).
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import BuildError, FMUNotFoundError
from . import build, native, stamps

KINDS = ("auto", "native", "python")
FMI_VERSIONS = ("auto", 2, 3)


def preferred() -> str:
    """native when this machine can build it, else python."""
    try:
        native.check()
        return "native"
    except BuildError:
        return "python"


def built(name: str, folder: Path) -> tuple[str, int] | None:
    """(kind, FMI version) of the current build of a built-in model in folder, or None (missing or stale)."""
    try:
        if not (Path(folder) / f"{name}.fmu").is_file():
            return None
        stamp = stamps.read_stamp(folder, name)
        if stamp.get("kind") == "native":
            fmi = stamp.get("fmi", 2)
            return ("native", fmi) if native.is_current(stamp, name, fmi) else None
        return ("python", 2) if build.is_current(stamp, build.BUILTIN[name], None) else None
    except (OSError, ValueError, AttributeError):
        return None


def built_kind(name: str, folder: Path) -> str | None:
    """The kind of the current build of a built-in model in folder, or None (missing or stale)."""
    found = built(name, folder)
    return None if found is None else found[0]


def builtin(name: str, fmu_dir: Path | None = None, kind: str = "auto", fmi="auto") -> Path:
    """The FMU of a built-in model of the given kind and FMI version (see the module docstring)."""
    if kind not in KINDS or fmi not in FMI_VERSIONS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)} and fmi one of auto, 2, 3; got {kind!r}, {fmi!r}")
    if kind == "python" and fmi == 3:
        raise BuildError("fmi_version 3 needs kind native or auto; the pythonfmu FMUs are FMI 2.0 only")
    folder = Path(fmu_dir or build.default_fmu_dir())
    found = built(name, folder)
    if found is not None and kind == "auto" and _in_cache(fmu_dir) and found[0] != preferred():
        found = None  # the user cache's auto is the faster kind, whatever an earlier build left there
    if found is not None and kind in ("auto", found[0]) and fmi in ("auto", found[1]):
        return folder / f"{name}.fmu"
    kind = "native" if kind == "auto" and fmi == 3 else kind
    fmi = 2 if fmi == "auto" else fmi
    if kind == "auto":
        kind, target = preferred(), folder
    else:
        label = "native-fmi3" if fmi == 3 else kind
        target = folder if found is None and built(name, folder / label) is None else folder / label
    return native.ensure_built(name, target, fmi) if kind == "native" else build.ensure_built(name, target)


def _in_cache(fmu_dir) -> bool:
    """Whether builds go to the user cache, not a folder that the user named."""
    return fmu_dir is None and not os.environ.get("PNEUCOSIM_FMU_DIR")


def resolve(ref: str, base_dir: Path | None = None, fmu_dir: Path | None = None, kind: str = "auto",
            fmi="auto") -> Path:
    """Turn an `fmu:` entry (a built-in name or a path to an .fmu file) into a file path."""
    if ref in build.BUILTIN:
        return builtin(ref, fmu_dir, kind, fmi)
    path = Path(ref).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise FMUNotFoundError(f"fmu '{ref}': not a built-in model ({', '.join(build.BUILTIN)}) "
                               f"and no such file: {path}")
    return path


def prepare(scenario, fmu_dir: Path | None = None) -> None:
    """Build every built-in FMU the scenario uses (in the parent, before parallel workers need them)."""
    for instance in scenario.instances:
        resolve(instance.fmu, scenario.base_dir, fmu_dir, instance.kind, instance.fmi_version)


def build_kind(kind: str = "auto", fmi: int = 2) -> str:
    """The kind that `pneucosim build` makes: kind, where auto is native for FMI 3.0, else preferred()."""
    if kind not in KINDS:
        raise BuildError(f"kind: expected one of {', '.join(KINDS)}, got {kind!r}")
    return kind if kind != "auto" else "native" if fmi == 3 else preferred()


def build_all(out=None, *, kind="auto", force=False, standalone=True, fmi=2) -> list[Path]:
    """pneucosim build: every built-in model as native FMUs (builtin/native.py, FMI 2 or 3) or as pythonfmu
    FMUs (builtin/build.py, FMI 2.0 only; standalone: with the loaders) into out. kind auto: build_kind().
    Without out the builds go where the runs look for that kind (builtin()): the preferred kind of FMI
    2.0 in the FMU folder itself, any other in its subfolder python/ or native-fmi3/, so an explicit
    build never changes what kind auto runs on."""
    if fmi not in (2, 3):
        raise BuildError(f"fmi: the FMI version is 2 or 3, got {fmi!r}")
    kind = build_kind(kind, fmi)
    if fmi == 3 and kind != "native":
        raise BuildError("fmi 3: only the native FMUs are built as FMI 3.0 (pneucosim build --fmi 3, without --pythonfmu)")
    folder = Path(out) if out is not None else build.default_fmu_dir()
    if out is None and (fmi == 3 or kind != preferred()):
        folder = folder / ("native-fmi3" if fmi == 3 else kind)
    make, current = _builder(kind, standalone, fmi)
    return [make(name, folder) if force else current(name, folder) for name in build.BUILTIN]


def _builder(kind: str, standalone, fmi: int):
    """The one builder interface of the two kinds: (build, ensure_built), each a function of (model name,
    folder) -> the FMU's path; build always builds, ensure_built only when the FMU there is stale."""
    if kind == "native":
        return (lambda name, folder: native.build(name, folder, fmi)), \
            (lambda name, folder: native.ensure_built(name, folder, fmi))
    return (lambda name, folder: build.build(name, folder, standalone)), \
        (lambda name, folder: build.ensure_built(name, folder, standalone))
