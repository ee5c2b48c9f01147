"""Dead times in the boundary study: the --dead-times list, the δ_min(τ)/δ_min(0) table and figure.

    --dead-times 0,0.25h,0.5h,1h,2h     seconds, or multiples of the row's h with a trailing 'h'

The theory curve of the figure is the frozen-coefficient ratio (g·h)_crit(D0)/(g·h)_crit(D0 + τ/h)
(deadtime.critical_gain, D0 = 0 Gauss-Seidel, 1 Jacobi) at γ = c1·h; the time-varying model and the
observation are the study's rows.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ScenarioError
from ..theory import deadtime


def parse_dead_times(text: str):
    """'0,0.25h,1e-5' -> a function h -> [τ in seconds, ...] (values ending in 'h' are multiples of h)."""
    items = []
    for part in str(text).split(","):
        part = part.strip()
        relative = part.endswith("h")
        try:
            value = float(part[:-1] if relative else part)
        except ValueError:
            raise ScenarioError(f"--dead-times {text}: '{part}' is not a number of seconds or a multiple "
                                "of h like 0.5h") from None
        if not (value >= 0.0 and math.isfinite(value)):
            raise ScenarioError(f"--dead-times {text}: '{part}': a dead time must be >= 0 and finite")
        items.append((value, relative))
    if not items:
        raise ScenarioError(f"--dead-times {text}: expected a list like 0,0.25h,0.5h,1h,2h")
    return lambda h: [value * h if relative else value for value, relative in items]


def _key(r):
    return round(r.get("dead_time", 0.0) / r["h"], 9)


def has_dead_times(rows) -> bool:
    return len({_key(r) for r in rows}) > 1 or any(r.get("dead_time", 0.0) for r in rows)


def ratio_rows(rows):
    """(h, algorithm, τ/h, observed, frozen, model ratios to the same h and algorithm at τ = 0)."""
    base = {(r["h"], r["algorithm"]): r for r in rows if r.get("dead_time", 0.0) == 0.0}
    out = []
    for r in rows:
        b = base.get((r["h"], r["algorithm"]))
        if b is not None:
            out.append((r["h"], r["algorithm"], _key(r), r["delta_min_observed"] / b["delta_min_observed"],
                        r["delta_min_theory"] / b["delta_min_theory"], r["delta_min_model"] / b["delta_min_model"]))
    return out


def table(rows) -> list[str]:
    """report.md lines: δ_min(τ)/δ_min(0) observed, frozen and model per (h, algorithm, τ/h)."""
    ratios = ratio_rows(rows)
    if not ratios or not has_dead_times(rows):
        return []
    out = ["", "Dead time: δ_min(τ)/δ_min(0) at the same h and algorithm:", "",
           "| h [s] | algorithm | τ/h | observed | theory (frozen) | theory (model) |", "|---|---|---|---|---|---|"]
    for h, algorithm, f, obs, frozen, model in ratios:
        out.append(f"| {h:.3g} | {algorithm} | {f:.4g} | {obs:.3f} | {frozen:.3f} | {model:.3f} |")
    return out


def theory_curve(gamma: float, base_delay: int, fractions) -> np.ndarray:
    """The frozen ratio (g·h)_crit(D0)/(g·h)_crit(D0 + τ/h) over τ/h."""
    base = deadtime.critical_gain(gamma, base_delay)
    return np.array([base / deadtime.critical_gain(gamma, base_delay + f) for f in fractions])


def figure(rows, path, title: str, c1: float = 2.0):
    """δ_min(τ)/δ_min(0) against τ/h: observed (markers per h), model (dashed), frozen theory (line)."""
    from ...figures import save, subplots
    fig, ax = subplots(figsize=(6.5, 4.6))
    ratios = ratio_rows(rows)
    top = max((f for _, _, f, *_ in ratios), default=2.0)
    grid = np.linspace(0.0, top, 161)
    hs = sorted({h for h, *_ in ratios})
    for color, algorithm, d0 in (("C0", "gauss-seidel", 0), ("C3", "jacobi", 1)):
        mine = [x for x in ratios if x[1] == algorithm]
        if not mine:
            continue
        ax.plot(grid, theory_curve(c1 * hs[0], d0, grid), "-", color=color, lw=1, label=f"{algorithm}: frozen theory")
        for marker, h in zip("os^v", hs):
            pts = sorted((f, obs, model) for hh, _, f, obs, _, model in mine if hh == h)
            f, obs, model = zip(*pts)
            ax.plot(f, model, "--", color=color, lw=0.8, alpha=0.6)
            ax.plot(f, obs, marker, color=color, mfc="none", label=f"{algorithm}: observed, h = {h:g} s (dashed: model)")
    ax.set_xlabel("dead time τ / h")
    ax.set_ylabel("δ_min(τ) / δ_min(0)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path, dpi=120)
