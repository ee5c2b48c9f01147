"""Where pneucosim keeps files, and writing them so that a reader never sees half of one and a results
folder never mixes two runs.

    cache_dir()                             $PNEUCOSIM_CACHE, else the user cache folder of the platform
                                            (platformdirs: ~/.cache/pneucosim on Linux, honouring
                                            $XDG_CACHE_HOME; %LOCALAPPDATA%\\pneucosim\\Cache on Windows)

    with atomic_write(path) as fh: ...      a temporary sibling file, renamed over path on success
    write_text(path, text)                  the same for a whole text
    with staged_folder(target, overwrite) as folder: ...
        the job writes into a temporary sibling folder, which is renamed into place when the block
        ends: on success; after a failure or an interrupt with its partial results and failed.txt (the
        error, on one line), so a folder is never half-made without saying so; after bad input found
        late (ScenarioError) not at all, so the corrected rerun finds no folder in its way. An
        existing target is refused unless overwrite, and then replaced whole (errors.OutputExistsError).
"""
from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputExistsError, ScenarioError, describe

FAILED = "failed.txt"  # in a results folder whose job failed after it started: the error, one line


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


def check_target(target: Path, overwrite: bool = False, folder: bool = True) -> None:
    """OutputExistsError unless target can become a job's output: absent, or overwrite (and then a folder
    for a results folder, a file for folder=False)."""
    target = Path(target)
    what = "folder" if folder else "file"
    if target.exists() and not overwrite:
        raise OutputExistsError(f"{{out}}: {quoted(target)} exists already; pass {{overwrite}} to replace it, "
                                f"or choose another {what}")
    if target.exists() and target.is_dir() != folder:
        raise ScenarioError(f"{target} is a {'file' if folder else 'folder'}, not a {what}")


def quoted(path: Path) -> str:
    """A path inside an OutputExistsError template (its braces doubled)."""
    return str(path).replace("{", "{{").replace("}", "}}")


@contextmanager
def staged_folder(target: Path, overwrite: bool = False):
    """Yield a fresh temporary folder beside target; rename it to target when the block ends (see above)."""
    target = Path(target)
    check_target(target, overwrite)
    target.parent.mkdir(parents=True, exist_ok=True)
    staged = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    try:
        yield staged
    except ScenarioError:  # bad input found late: nothing is left, the corrected rerun just works
        shutil.rmtree(staged, ignore_errors=True)
        raise
    except BaseException as exc:  # also KeyboardInterrupt: the partial results, marked failed
        mark_failed(staged, exc)
        _put_in_place(staged, target)
        raise
    _put_in_place(staged, target)


def mark_failed(folder: Path, exc: BaseException) -> None:
    """Write failed.txt into a results folder whose job stopped with exc."""
    why = "interrupted" if isinstance(exc, KeyboardInterrupt) else describe(exc)
    write_text(Path(folder) / FAILED, f"failed: {why}\n")


def _put_in_place(staged: Path, target: Path) -> None:
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.replace(target, old / target.name)
    os.chmod(staged, 0o755)
    os.replace(staged, target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
