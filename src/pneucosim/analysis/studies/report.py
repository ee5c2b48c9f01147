"""report.md of a boundary study: the table and the fitted slopes and ratios (study.py makes the rows)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ...cosim.metrics import CHATTERING_RULE
from ...files import write_text
from .deadtime_report import has_dead_times, table as dead_time_table
from ..theory.numerics import fit_order as slope  # least-squares log-log slope


def _table(rows) -> list[str]:
    tau = has_dead_times(rows)
    out = ["| h [s] | algorithm | " + ("τ/h | " if tau else "") + "δ_min observed [lo, hi] | theory (frozen) "
           "| obs/frozen | theory (model) | obs/model | best max \\|e\\| | best rms e | runs |",
           "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if tau else "")]
    for r in rows:
        lead = f"| {r['h']:.3g} | {r['algorithm']} | " + (f"{r['dead_time'] / r['h']:.4g} | " if tau else "")
        out.append(f"{lead}{r['delta_min_observed']:.5g} [{r['delta_lo']:.5g}, "
                   f"{r['delta_hi']:.5g}] | {r['delta_min_theory']:.5g} | {r['ratio']:.3f} | "
                   f"{r['delta_min_model']:.5g} | {r['ratio_model']:.3f} | {r['best_max_abs_error']:.3g} | "
                   f"{r['best_rms_error']:.3g} | {r['runs']} |")
    return out


def _ratios(rows) -> list[str]:
    by = {(r["algorithm"], r["h"]): r for r in rows if not r.get("dead_time")}
    hs = sorted({h for a, h in by if (("gauss-seidel", h) in by and ("jacobi", h) in by)})
    if not hs:
        return []
    out = ["", "Delayed / undelayed (jacobi / gauss-seidel):", "",
           "| h [s] | observed | theory (frozen) | theory (model) |", "|---|---|---|---|"]
    for h in hs:
        j, g = by[("jacobi", h)], by[("gauss-seidel", h)]
        out.append(f"| {h:.3g} | {j['delta_min_observed'] / g['delta_min_observed']:.3f} | "
                   f"{j['delta_min_theory'] / g['delta_min_theory']:.3f} | "
                   f"{j['delta_min_model'] / g['delta_min_model']:.3f} |")
    return out


def _failed(rows) -> list[str]:
    failed = [r for r in rows if r.get("status", "ok") != "ok"]
    if not failed:
        return []
    return ["", f"Failed pairs ({len(failed)}; not in the table, the slopes or the figure):", ""] + \
           [f"- h = {r['h']:.3g}, {r['algorithm']}: {r['error']}" for r in failed]


DEFAULT_UNITS = {"delta": "mm/s", "e": "mm"}  # the controller FMU's delta and e, as its table declares them


def controller_units(plan) -> dict:
    """{"delta", "e", "S"} -> the unit of the loop's controller variable, as its FMU declares it."""
    from ...cosim.results import NO_UNIT, units_of
    from ..theory.loop import loop, plant_model
    units, ctl = units_of(plan), loop(plan.scenario, plant_model(plan.scenario)).controller_name
    return {name: units.get(f"{ctl}.{name}", NO_UNIT) for name in ("delta", "e", "S")}


def figure(rows, path: Path, title: str, units: dict | None = None) -> Path:
    """Observed δ_min (points) and both theories (lines) against h, log-log, one colour per algorithm.
    units: {"delta": ..., "e": ...} as the controller FMU declares them (default DEFAULT_UNITS)."""
    units = {**DEFAULT_UNITS, **(units or {})}
    from ...figures import save, subplots
    fig, ax = subplots(figsize=(6.5, 4.6))
    rows = [r for r in rows if r.get("status", "ok") == "ok"]
    for color, algorithm in zip(("C0", "C3"), sorted({r["algorithm"] for r in rows})):
        mine = [r for r in rows if r["algorithm"] == algorithm]
        h = [r["h"] for r in mine]
        ax.loglog(h, [r["delta_min_theory"] for r in mine], "-", color=color, lw=1,
                  label=f"{algorithm}: theory, frozen (max b·K·h/(gh)crit)")
        ax.loglog(h, [r["delta_min_model"] for r in mine], "--", color=color, lw=1,
                  label=f"{algorithm}: theory, time-varying model")
        ax.loglog(h, [r["delta_min_observed"] for r in mine], "o", color=color, label=f"{algorithm}: observed")
    ax.set_xlabel("communication step h [s]")
    ax.set_ylabel(f"smallest chatter-free δ [{units['delta']}]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # none when every pair failed
        ax.legend(fontsize=7)
    return save(fig, path, dpi=120)

def write(rows, path: Path, scenario_name: str, wall_time_s: float, units: dict | None = None) -> Path:
    """report.md; units as for figure()."""
    units = {**DEFAULT_UNITS, **(units or {})}
    failed = _failed(rows)
    rows = [r for r in rows if r.get("status", "ok") == "ok"]
    lines = [f"# δ_min(h) for {scenario_name}", "",
             f"Chattering rule: {CHATTERING_RULE}. Search in log δ around the time-varying model's δ_min to",
             "2 %; the observed value is the geometric mean of the bracket (runs: co-simulations of the pair).",
             "'frozen' is the instantaneous sampled stability limit along the",
             "reference trajectory (the design bound); 'model' is the time-varying recursion along it that a",
             "finite run can observe (docs/theory.md).",
             f"Units: h in s, δ in {units['delta']}, |e| and rms e in {units['e']} (as the FMUs declare them).", ""] \
        + _table(rows) + failed + _ratios(rows) \
        + dead_time_table(rows) + [""]
    lines.append("| algorithm | slope of log δ_min vs log h (observed) | (frozen theory) | slope of best max \\|e\\| vs h |")
    lines.append("|---|---|---|---|")
    for algorithm in sorted({r["algorithm"] for r in rows}):
        mine = [r for r in rows if r["algorithm"] == algorithm and not r.get("dead_time")]
        if not mine:
            continue
        h = [r["h"] for r in mine]
        lines.append(f"| {algorithm} | {slope(h, [r['delta_min_observed'] for r in mine]):.3f} | "
                     f"{slope(h, [r['delta_min_theory'] for r in mine]):.3f} | "
                     f"{slope(h, [r['best_max_abs_error'] for r in mine]):.3f} |")
    worst = max((abs(r["ratio_model"] - 1) for r in rows), default=np.nan)
    runs = [r["runs"] for r in rows]
    lines += ["", f"Largest |observed/model − 1|: {worst:.3f}. Runs per pair: mean {np.mean(runs) if runs else np.nan:.1f}, "
              f"max {max(runs, default=0)}. Study wall time {wall_time_s:.0f} s (this invocation).", ""]
    write_text(path, "\n".join(lines))
    return Path(path)
