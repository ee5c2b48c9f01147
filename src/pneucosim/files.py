"""Where pneucosim keeps files, and writing them so that a reader never sees half of one and a results
folder never mixes two runs.

    cache_dir()                             $PNEUCOSIM_CACHE, else the user cache folder of the platform
                                            (platformdirs: ~/.cache/pneucosim on Linux, honouring
                                            $XDG_CACHE_HOME; %LOCALAPPDATA%\\pneucosim\\Cache on Windows)

    with atomic_write(path) as fh: ...      a temporary sibling file, renamed over path on success
    write_text(path, text)                  the same for a whole text
    with staged_folder(target, overwrite) as folder: ...
        the job writes into a temporary sibling folder, which is renamed into place when the block
        ends, whatever the outcome (a failed or interrupted run keeps its partial results); an existing
        target is refused unless overwrite, and then replaced whole.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import ScenarioError


def cache_dir() -> Path:
    """The folder of everything pneucosim builds for itself: FMUs, the compiled helpers."""
    if os.environ.get("PNEUCOSIM_CACHE"):
        return Path(os.environ["PNEUCOSIM_CACHE"])
    from platformdirs import user_cache_dir
    return Path(user_cache_dir("pneucosim", appauthor=False))


@contextmanager
def atomic_write(path: Path, mode: str = "w", **open_options):
    """Open a temporary file beside path; on success it replaces path (os.replace), else it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, staged = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **open_options) as fh:
            yield fh
        os.chmod(staged, 0o644)
        os.replace(staged, path)
    finally:
        if os.path.exists(staged):
            os.unlink(staged)


def write_text(path: Path, text: str) -> Path:
    with atomic_write(path, encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def check_target(target: Path, overwrite: bool = False, what: str = "--out") -> None:
    """ScenarioError unless target can become a results folder (absent, or a folder and overwrite)."""
    target = Path(target)
    if target.exists() and not overwrite:
        raise ScenarioError(f"{what}: {target} exists already; pass --overwrite (overwrite=True) to replace "
                            f"it, or choose another folder")
    if target.exists() and not target.is_dir():
        raise ScenarioError(f"{what}: {target} is a file, not a folder")


@contextmanager
def staged_folder(target: Path, overwrite: bool = False, what: str = "--out"):
    """Yield a fresh temporary folder beside target; rename it to target when the block ends."""
    target = Path(target)
    check_target(target, overwrite, what)
    target.parent.mkdir(parents=True, exist_ok=True)
    staged = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    try:
        yield staged
    finally:
        _put_in_place(staged, target)


def _put_in_place(staged: Path, target: Path) -> None:
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.replace(target, old / target.name)
    os.chmod(staged, 0o755)
    os.replace(staged, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
