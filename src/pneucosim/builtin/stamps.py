"""The build record of a built-in FMU: what it was built from, so that a current build is reused.

In a cache folder the record is <name>.fmu.json beside the FMU; in a folder that the user asked for
by name (`pneucosim build --out DIR`) seal() moves it into the FMU's zip comment, so that the folder
holds the FMUs alone and --fmu-dir DIR still uses them as they are.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

SEAL = "pneucosim-build "  # a sealed FMU's zip comment: this, then its build record as JSON


def read_stamp(folder: Path, name: str) -> dict:
    """The build record of folder/<name>.fmu: <name>.fmu.json beside it (a cache folder), else the one
    that a sealed FMU keeps in its zip comment (seal()); {} when there is none."""
    folder = Path(folder)
    try:
        return json.loads((folder / f"{name}.fmu.json").read_text())
    except FileNotFoundError:
        pass
    except (OSError, ValueError):
        return {}
    try:
        with zipfile.ZipFile(folder / f"{name}.fmu") as z:
            comment = z.comment.decode("utf-8", "replace")
        return json.loads(comment[len(SEAL):]) if comment.startswith(SEAL) else {}
    except (OSError, ValueError, zipfile.BadZipFile):
        return {}


def seal(fmus: list[Path]) -> list[Path]:
    """Move each FMU's build record into its zip comment and remove the record and the lock file, so a
    folder asked for by name (`pneucosim build --out DIR`) holds the FMUs alone; read_stamp still
    knows them, so --fmu-dir DIR uses them as they are."""
    for fmu in map(Path, fmus):
        record = fmu.with_name(fmu.name + ".json")
        if record.exists():
            with zipfile.ZipFile(fmu, "a") as z:
                z.comment = (SEAL + json.dumps(json.loads(record.read_text()))).encode()
            record.unlink()
        (fmu.parent / ".lock").unlink(missing_ok=True)
    return [Path(f) for f in fmus]
