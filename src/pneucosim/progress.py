"""Progress bars: one kind for every job, shown only where a person watches.

    bar(total, unit, show=progress)     a tqdm bar on stderr that appears once the job has run 2 s,
                                        and only when stderr is a terminal: logs and CI output get none

Every command that can run longer than 2 s (run, sweep, boundary, laws, convergence, reference,
design --verify) draws its bar with this, and --quiet (progress=False in the API) turns it off.
"""
from __future__ import annotations

import sys

DELAY_S = 2.0


def shown(progress: bool) -> bool:
    """Whether a bar is drawn: asked for, and stderr is a terminal."""
    try:
        return bool(progress) and sys.stderr.isatty()
    except (AttributeError, ValueError):  # no stderr, or a closed one
        return False


def bar(total, unit: str, show: bool = True, **options):
    """A tqdm bar over total units (disabled unless shown(show)); close() it, or use it as a context."""
    from tqdm import tqdm
    options = {"delay": DELAY_S, "leave": False, "mininterval": 0.5, **options}
    return tqdm(total=total, unit=unit, disable=not shown(show), **options)
