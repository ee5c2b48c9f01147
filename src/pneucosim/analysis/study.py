"""The boundary study: δ_min(h) measured by co-simulation beside the theory, for both couplings.

    pneucosim boundary SCENARIO --steps 1e-6:1e-3:7 [--algorithm gauss-seidel|jacobi|both] [--out DIR]

For every (h, algorithm) pair, in parallel over a local process pool:
    observed   boundary.delta_min_observed: bisection in log δ to 2 % with the chattering rule of
               metrics.py (the same rule as metrics.json's `chattering`)
    theory     theory.theory_for: the frozen-coefficient limit max b·K·h/(g·h)_crit (the design bound)
               and the time-varying model of the same recursion (what a finite run can observe)
    best error max and rms |e| after the transient at the smallest δ found not to chatter
Writes boundary.csv, boundary.png (log-log) and report.md (the table, the fitted slope of log δ_min
against log h, the delayed/undelayed ratio and the slope of the best error against h).
"""
from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import numpy as np

from ..config import scenario
from ..errors import ScenarioError
from ..files import atomic_write
from ..fmi import build as fmus, system
from ..sweeps.executors import LocalPool
from . import boundary, theory
from .loop import loop

COLUMNS = ("h", "algorithm", "dead_time", "delta_min_observed", "delta_lo", "delta_hi", "delta_min_theory",
           "delta_min_model", "ratio", "ratio_model", "best_max_abs_error", "best_rms_error", "runs",
           "wall_time_s")


def parse_steps(text: str) -> list[float]:
    """'1e-6:1e-3:7' (n log-spaced steps, ends included) or '1e-5,1e-4' into a list of steps."""
    try:
        if ":" in text:
            lo, hi, n = text.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
            steps = list(np.logspace(math.log10(lo), math.log10(hi), n)) if n > 1 else [lo]
        else:
            steps = [float(x) for x in text.split(",")]
    except ValueError:
        raise ScenarioError(f"--steps {text}: expected LO:HI:N (log-spaced) or a list like 1e-5,1e-4") from None
    if not steps or any(not h > 0 for h in steps):
        raise ScenarioError(f"--steps {text}: every step must be > 0")
    return [float(h) for h in steps]


def boundary_point(raw: dict, base_dir: str, fmu_dir: str | None, h: float, algorithm: str,
                   dead_time: float | None = None) -> dict:
    """One row of the study (module-level and plain data, so pool workers can run it).

    dead_time: the plant's dead time τ [s] for this row (None: the scenario's own)."""
    started = time.perf_counter()
    s = scenario.parse(raw, base_dir=Path(base_dir))
    extra = () if dead_time is None else (f"{loop(s).plant_name}.dead_time={dead_time!r}",)
    found = boundary.delta_min_observed(s, h, algorithm, overrides=extra, fmu_dir=fmu_dir and Path(fmu_dir))
    trial = boundary.with_step(s, h, algorithm, extra)
    th = theory.theory_for(trial, model=True)
    above = found.above or {}
    return {"h": h, "algorithm": algorithm, "dead_time": th["dead_time"], "delta_min_observed": found.value, "delta_lo": found.lo,
            "delta_hi": found.hi, "delta_min_theory": th["delta_min"], "delta_min_model": th["delta_min_model"],
            "ratio": found.value / th["delta_min"], "ratio_model": found.value / th["delta_min_model"],
            "best_max_abs_error": above.get("max_abs_error_after_transient", math.nan),
            "best_rms_error": above.get("rms_error_after_transient", math.nan), "runs": found.calls,
            "wall_time_s": time.perf_counter() - started}


def run_study(s, steps, algorithms, *, workers=None, fmu_dir=None, quiet=True, dead_times=None) -> list[dict]:
    """All rows, sorted by algorithm, dead time, then h. The FMUs are built once here, before the workers
    start. dead_times: a function h -> list of τ [s] (deadtime_report.parse_dead_times), None: the scenario's."""
    from tqdm import tqdm

    system.plan(s, fmu_dir)
    fmu_dir = Path(fmu_dir or fmus.default_fmu_dir()).resolve()
    fmus.build_all(fmu_dir, standalone=None)
    jobs = [(h, a, tau) for a in algorithms for h in steps for tau in (dead_times(h) if dead_times else [None])]
    pool = LocalPool(max(1, min(workers or 2, len(jobs))))
    rows = []
    try:
        futures = [pool.submit(boundary_point, s.raw, str(s.base_dir), str(fmu_dir), h, a, tau) for h, a, tau in jobs]
        for future in tqdm(pool.as_completed(futures), total=len(futures), disable=quiet, unit="h"):
            rows.append(future.result())
    except BaseException:
        pool.close(cancel=True)
        raise
    pool.close()
    return sorted(rows, key=lambda r: (r["algorithm"], r["dead_time"] / r["h"], r["h"]))


def write_csv(rows, path: Path) -> Path:
    with atomic_write(path, newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return Path(path)


def figure(rows, path: Path, title: str) -> Path:
    """Observed δ_min (points) and both theories (lines) against h, log-log, one colour per algorithm."""
    from ..figures import save, subplots
    fig, ax = subplots(figsize=(6.5, 4.6))
    for color, algorithm in zip(("C0", "C3"), sorted({r["algorithm"] for r in rows})):
        mine = [r for r in rows if r["algorithm"] == algorithm]
        h = [r["h"] for r in mine]
        ax.loglog(h, [r["delta_min_theory"] for r in mine], "-", color=color, lw=1,
                  label=f"{algorithm}: theory, frozen (max b·K·h/(gh)crit)")
        ax.loglog(h, [r["delta_min_model"] for r in mine], "--", color=color, lw=1,
                  label=f"{algorithm}: theory, time-varying model")
        ax.loglog(h, [r["delta_min_observed"] for r in mine], "o", color=color, label=f"{algorithm}: observed")
    ax.set_xlabel("communication step h [s]")
    ax.set_ylabel("smallest chatter-free δ")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, path, dpi=120)
