"""The valve study: the rig's δ_min(h) for several valve classes beside the idealised plant, the
crossover where the sampling takes over from the valve, and the errors just above δ_min.

    pneucosim valves SCENARIO [SCENARIO ...] --steps 1e-5,1e-4,1e-3,2e-3,5e-3,1e-2 [--algorithm both]
                     [--margin 1.1] [--out DIR] [--overwrite] [--workers N]

Each scenario is one valve class of the rig's step experiment (scenarios/rig_step_*.yaml). For each,
the boundary study (study.run_study: the rig theory (rig_theory.theory_for) as the prediction, a bracket search to 2 %
with the chattering rule) gives δ_min(h) per coupling; a run at margin·δ_min then gives max |e| after
the transient and the static error of each hold phase: |mean e| over the last HOLD_TAIL seconds before
each jump of r and before the end. Beside them, at the same b·K: the idealised plant's limit
b·K·h/(g·h)_crit ((g·h)_crit = 2 Gauss-Seidel, 1 Jacobi), and the crossover h_c where that line meets
the valve's plateau (the δ_min measured at the smallest h): h_c = (g·h)_crit·δ_min(h_min)/(b·K).
Writes valves.csv, valves.png and report.md.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ...cosim import runner
from ...errors import ScenarioError
from ...files import atomic_write, write_text
from ...config import scenario as scenario_mod
from ..theory import rig as rig_theory, theory
from ..theory.loop import RIG, breakpoints, loop, plant_model
from . import study

HOLD_TAIL = 0.3  # s: the end of a hold phase over which its static error is averaged
COLUMNS = ("valve", "f_v", "h", "algorithm", "delta_min_observed", "delta_lo", "delta_hi", "delta_min_theory",
           "ratio", "delta_ideal", "bK", "T_a", "regime", "delta_run", "max_abs_error", "static_errors",
           "status", "error")


def crossover(rows) -> list[dict]:
    """Per valve and coupling: the plateau δ_min(h_min) and the h where the idealised line reaches it."""
    out = []
    for key in sorted({(r["valve"], r["algorithm"]) for r in rows if r["status"] == "ok"}):
        group = sorted((r for r in rows if (r["valve"], r["algorithm"]) == key and r["status"] == "ok"),
                       key=lambda r: r["h"])
        first = group[0]
        crit = theory.critical_gain(0.0, theory.coupling_of(key[1]))
        out.append({"valve": key[0], "algorithm": key[1], "plateau": first["delta_min_observed"],
                    "h_crossover": crit * first["delta_min_observed"] / first["bK"],
                    "h_crossover_theory": crit * first["T_a"]})
    return out


def hold_errors(s, t, e) -> list[float]:
    """|mean e| over the last HOLD_TAIL seconds before each jump of r and before the end of the run."""
    ends = [*breakpoints(s, loop(s, RIG)), s.master.stop_time]
    return [float(abs(np.mean(e[(t >= end - HOLD_TAIL - 1e-12) & (t < end - 1e-12)]))) for end in ends]


def errors_at(trial, delta: float, fmu_dir=None) -> dict:
    """max |e| after the transient and the hold phases' static errors of a run at δ."""
    ref = trial.metrics.boundary
    run = scenario_mod.with_values(trial, {".".join(ref): float(delta)})
    result = runner.run(run, None, trace=True, plot=False, fmu_dir=fmu_dir)
    name = ".".join(trial.metrics.error)
    if name not in result.trace.dtype.names:
        raise ScenarioError(f"valves: the trace must record {name} (output.variables) for the static errors")
    return {"max_abs_error": result.metrics["max_abs_error_after_transient"],
            "static_errors": hold_errors(trial, result.trace["time"], result.trace[name]),
            "chattering_at_run": result.metrics["chattering"]}


def valve_rows(s, steps, algorithms, *, margin=1.1, workers=None, fmu_dir=None, quiet=True) -> list[dict]:
    """The study's rows of one valve-class scenario (module docstring)."""
    if plant_model(s) != RIG:
        raise ScenarioError(f"valves: {s.name} holds no PneumaticRig (the study is of the rig's valves)")
    f_v = loop(s, RIG).pieces[0].plant.f_v
    rows = []
    for row in study.run_study(s, steps, algorithms, workers=workers, fmu_dir=fmu_dir, quiet=quiet):
        out = {c: row.get(c, math.nan) for c in COLUMNS}
        out.update(valve=s.name, f_v=f_v, status=row["status"], error=row["error"], static_errors="")
        if row["status"] == "ok":
            trial = study.pair_scenario(s, {"h": row["h"], "algorithm": row["algorithm"], "dead_time": None})
            th = rig_theory.theory_for(trial)
            crit = theory.critical_gain(0.0, th["coupling"])
            delta = margin * row["delta_min_observed"]
            errors = errors_at(trial, delta, fmu_dir)
            out.update(bK=th["bK_worst"], T_a=th["T_a"], regime=th["regime"],
                       delta_ideal=th["bK_worst"] * row["h"] / crit, delta_run=delta,
                       max_abs_error=errors["max_abs_error"], static_errors=json.dumps(errors["static_errors"]))
        rows.append(out)
    return rows


def figure(rows, path, title):
    """δ_min(h) per valve class and coupling (points), the rig theory (lines) and the idealised plant."""
    from ...figures import save, subplots
    fig, ax = subplots(figsize=(6.8, 4.8))
    ok = [r for r in rows if r["status"] == "ok"]
    valves = sorted({r["valve"] for r in ok}, key=lambda v: -next(r["f_v"] for r in ok if r["valve"] == v))
    for i, valve in enumerate(valves):
        for algorithm, marker, line in (("gauss-seidel", "o", "-"), ("jacobi", "s", "--")):
            group = sorted((r for r in ok if r["valve"] == valve and r["algorithm"] == algorithm), key=lambda r: r["h"])
            if not group:
                continue
            h = [r["h"] for r in group]
            ax.loglog(h, [r["delta_min_observed"] for r in group], marker, color=f"C{i}", mfc="none",
                      label=f"{valve} ({group[0]['f_v']:g} Hz), {algorithm}")
            ax.loglog(h, [r["delta_min_theory"] for r in group], line, color=f"C{i}", lw=0.8)
    for algorithm, line in (("gauss-seidel", "-"), ("jacobi", "--")):
        group = sorted((r for r in ok if r["algorithm"] == algorithm and r["valve"] == valves[0]), key=lambda r: r["h"])
        if group:
            ax.loglog([r["h"] for r in group], [r["delta_ideal"] for r in group], line, color="k", lw=1.2,
                      label=f"idealised plant (eq. 3), {algorithm}")
    ax.set_xlabel("communication step h [s]")
    ax.set_ylabel("δ_min [mm/s]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6)
    return save(fig, path, dpi=120)


def table(rows) -> list[str]:
    lines = ["| valve | h [s] | coupling | δ_min observed [lo, hi] [mm/s] | theory [mm/s] | obs/theory | "
             "idealised [mm/s] | max \\|e\\| at run [mm] | static \\|e\\| per hold [mm] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] != "ok":
            lines.append(f"| {r['valve']} | {r['h']:g} | {r['algorithm']} | failed: {r['error']} |||||")
            continue
        static = ", ".join(f"{x:.3g}" for x in json.loads(r["static_errors"]))
        lines.append(f"| {r['valve']} | {r['h']:g} | {r['algorithm']} | {r['delta_min_observed']:.4g} "
                     f"[{r['delta_lo']:.4g}, {r['delta_hi']:.4g}] | "
                     f"{r['delta_min_theory']:.4g} | {r['ratio']:.3f} | {r['delta_ideal']:.4g} | "
                     f"{r['max_abs_error']:.3g} | {static} |")
    return lines


def write(rows, out: Path, title: str, command: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "valves.csv", newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    figure(rows, out / "valves.png", title)
    cross = ["| valve | coupling | plateau δ_min [mm/s] | crossover h_c observed [s] | theory (g·h)_crit·T_a [s] |",
             "|---|---|---|---|---|"]
    cross += [f"| {c['valve']} | {c['algorithm']} | {c['plateau']:.4g} | {c['h_crossover']:.3g} | "
              f"{c['h_crossover_theory']:.3g} |" for c in crossover(rows)]
    write_text(out / "report.md", "\n".join([f"# {title}", "", f"Command: `{command}`", "", *table(rows), "",
                                             "## Crossover", "", *cross]) + "\n")
