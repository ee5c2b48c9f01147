"""Sweep figures: a heatmap of one metric over two grid axes, with the theoretical δ_min(h) drawn over it.

Only draws to PNG files (figures.py); never shows a window. One heatmap per combination of the
other grid axes' values (one per algorithm for an (h, δ) grid over both couplings). Cells of failed
points carry an x, diverged ones a triangle, points not run yet stay grey.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Callable

import numpy as np
from matplotlib.colors import LogNorm, Normalize

from ..figures import save, subplots
from .store import canonical

Overlay = Callable[[object, dict], "tuple[Callable[[float], float], str] | None"]
MARKERS = {"failed": ("x", "failed"), "diverged": ("^", "diverged")}


def _log_axis(values) -> bool:
    values = np.asarray(values, dtype=float)
    return bool(np.all(values > 0) and (len(values) == 1 or values.max() / values.min() >= 10))


def _edges(values, log: bool) -> np.ndarray:
    """Cell edges around sorted cell centres: midpoints (geometric on a log axis), ends mirrored."""
    u = np.log10(values) if log else np.asarray(values, dtype=float)
    if len(u) == 1:
        edges = np.array([u[0] - 0.5, u[0] + 0.5]) if log or u[0] == 0 else u[0] * np.array([0.5, 1.5])
    else:
        mid = (u[1:] + u[:-1]) / 2
        edges = np.concatenate([[2 * u[0] - mid[0]], mid, [2 * u[-1] - mid[-1]]])
    return 10 ** edges if log else edges


def _norm(grid):
    finite = grid[np.isfinite(grid)]
    if not finite.size:
        return None
    lo, hi = float(finite.min()), float(finite.max())
    if lo > 0 and hi / lo > 100:
        return LogNorm(lo, hi)
    return Normalize(lo, hi if hi > lo else lo + 1)


def heatmap(x_values, y_values, cells, out: Path, *, x_label: str, y_label: str, metric: str, title: str = "",
            boundary: Callable[[float], float] | None = None, boundary_label: str = "theory") -> Path:
    """Draw `metric` over the (x, y) grid; cells: (x, y, status, value) per stored point.

    boundary: an optional curve y = boundary(x), evaluated at the x values and drawn over the map.
    """
    ux, uy = sorted(set(x_values)), sorted(set(y_values))
    grid = np.full((len(uy), len(ux)), np.nan)
    marks = {status: [] for status in MARKERS}
    for x, y, status, value in cells:
        if status == "ok" and value is not None:
            grid[uy.index(y), ux.index(x)] = float(value)
        elif status in marks:
            marks[status].append((x, y))
    xlog, ylog = _log_axis(ux), _log_axis(uy)
    fig, ax = subplots(figsize=(7.5, 5.5))
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(_edges(ux, xlog), _edges(uy, ylog), np.ma.masked_invalid(grid), cmap="viridis",
                         norm=_norm(grid), shading="flat")
    fig.colorbar(mesh, ax=ax, label=metric)
    for status, points in marks.items():
        if points:
            ax.scatter(*zip(*points), marker=MARKERS[status][0], color="red", s=30, label=MARKERS[status][1])
    if boundary is not None:
        ax.plot(ux, [boundary(x) for x in ux], color="white", lw=2.0, ls="--", label=boundary_label)
    ax.set(xscale="log" if xlog else "linear", yscale="log" if ylog else "linear", xlabel=x_label,
           ylabel=y_label, title=title, xlim=_edges(ux, xlog)[[0, -1]], ylim=_edges(uy, ylog)[[0, -1]])
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    return save(fig, out, dpi=110)


def _slug(value) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", str(value)).strip("-")


def _with_unit(name: str, units: dict) -> str:
    return f"{name} [{units[name]}]" if units.get(name) else name


def sweep_heatmaps(sweep, rows, out_dir: Path, overlay: Overlay | None = None, units: dict | None = None) -> list[Path]:
    """One heatmap of sweep.metric per combination of the non-axis grid values; -> PNG paths.

    overlay(sweep, point) gives the curve drawn over the map of the group holding `point`, and its
    label, or None (the boundary study's theory line: analysis.studies.overlay.theory_line).
    units: grid key or metric -> unit (spec.key_units), written on the axes and the colour bar.
    """
    units = units or {}
    if sweep.heatmap is None or not rows:
        return []
    x, y = sweep.heatmap
    axes = dict(sweep.axes)
    others = [k for k in sweep.keys if k not in (x, y)]
    groups = {}
    for row in rows:
        groups.setdefault(tuple(canonical(row["point"][k]) for k in others), []).append(row)
    out = []
    for group in groups.values():
        fixed = {k: group[0]["point"][k] for k in others}
        suffix = "".join("_" + _slug(value) for value in fixed.values())
        theory = overlay(sweep, group[0]["point"]) if overlay else None
        cells = [(r["point"][x], r["point"][y], r["status"], r["metrics"].get(sweep.metric)) for r in group]
        label = ", ".join(f"{k} = {value}" for k, value in fixed.items())
        out.append(heatmap(axes[x], axes[y], cells, Path(out_dir) / f"heatmap_{sweep.metric}{suffix}.png",
                           x_label=_with_unit(x, units), y_label=_with_unit(y, units),
                           metric=_with_unit(sweep.metric, units),
                           title=f"{sweep.name}: {sweep.metric}" + (f"\n{label}" if label else ""),
                           boundary=theory[0] if theory else None,
                           boundary_label=theory[1] if theory else ""))
    return out
