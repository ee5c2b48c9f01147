"""The one place matplotlib is set up: the Agg backend, so figures go to PNG files and never open a window.

Every figure of pneucosim (the run figure, sweep heatmaps, the boundary study, the convergence plot)
is drawn with subplots() and written with save(). Importing this module loads matplotlib, so the
modules that draw import it inside their drawing functions: computing never pays for plotting.
"""
from __future__ import annotations

from pathlib import Path

from .files import atomic_write

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)


def subplots(*args, **kwargs):
    """plt.subplots on the Agg backend: (figure, axes)."""
    return plt.subplots(*args, **kwargs)


def save(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write the figure as PNG (creating the folder) and free it; returns the path."""
    fig.tight_layout()
    try:
        with atomic_write(path, "wb") as fh:
            fig.savefig(fh, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return Path(path)
