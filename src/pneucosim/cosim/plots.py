"""The run figure from a results folder's trace: y and ym, e, u and S/δ against time (PNG only)."""
from __future__ import annotations

from pathlib import Path

from ..figures import save, subplots
from .recorder import read_trace
from .results import NO_UNIT, unit_of


def run_figure(trace: Path, out: Path, delta: float | None, title: str = "", units: dict | None = None) -> Path | None:
    """y and ym, e, u and S/δ against time from a trace (panels whose columns are missing are skipped).
    units: 'instance.variable' -> unit (results.units_of), written on each axis as [unit]."""
    names, data = read_trace(trace)
    col = {n.split(".", 1)[-1]: data[:, i] for i, n in enumerate(names)}
    unit = {n.split(".", 1)[-1]: unit_of(units or {}, n) for n in names}
    if delta:
        for side in ("min", "max"):
            if f"S:{side}" in col:
                col[f"S/δ:{side}"] = col[f"S:{side}"] / delta
    t = data[:, 0]
    panels = [(("y", "ym"), f"position [{unit.get('y', NO_UNIT)}]"), (("e",), f"error e [{unit.get('e', NO_UNIT)}]"),
              (("u",), f"command u [{unit.get('u', NO_UNIT)}]")]
    if delta:
        col["S/δ"] = col["S"] / delta if "S" in col else None
        panels.append((("S/δ",), f"S/δ [{NO_UNIT}]"))
    panels = [(keys, label) for keys, label in panels if any(col.get(k) is not None for k in keys)]
    if not panels or len(t) < 2:
        return None
    fig, axes = subplots(len(panels), 1, sharex=True, figsize=(8, 2.2 * len(panels)), squeeze=False)
    for ax, (keys, label) in zip(axes[:, 0], panels):
        for key in keys:
            if col.get(key) is not None:
                if f"{key}:min" in col:  # the per-step extremes between rows
                    ax.fill_between(t, col[f"{key}:min"], col[f"{key}:max"], alpha=0.35, lw=0,
                                    label=f"{key} (min-max per row)")
                ax.plot(t, col[key], lw=0.8, label=key)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if len(ax.get_legend_handles_labels()[0]) > 1:
            ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    return save(fig, out, dpi=110)
