"""The boundary study: δ_min(h) measured by co-simulation beside the theory, for both couplings.

    pneucosim boundary SCENARIO --steps 1e-6:1e-3:7 [--algorithm gauss-seidel|jacobi|both] [--out DIR]
                       [--workers N] [--scheduler local|ADDRESS] [--resume] [--overwrite]

For every pair (h, algorithm, and the plant's dead time τ with --dead-times):
    theory     theory.theory_for: the frozen-coefficient limit max b·K·h/(g·h)_crit (the design bound)
               and the time-varying model of the same recursion (what a finite run can observe)
    observed   a search around the model's δ_min (numerics.BracketSearch) to 2 % with the chattering
               rule of metrics.py (the same rule as metrics.json's `chattering`): most pairs take 2-4 runs
    best error max and rms |e| after the transient at the smallest δ found not to chatter

Every theory and every trial is one task on the sweeps' executors (sweeps/executors.py: a local
process pool, or Dask with --scheduler; one worker runs in this process). The parent keeps the
workers busy: one trial per pair while other pairs wait, several trials of one pair at once (a k-ary
round) when fewer pairs than workers remain. Each result is stored as it arrives (study_store.py), so
--resume redoes neither a finished pair nor a stored trial. A pair that fails (a bad trial, no
boundary within reach) is a row with status failed and its one-line error; the others go on.
Writes boundary.csv, boundary.png (log-log) and report.md (the table, the fitted slope of log δ_min
against log h, the delayed/undelayed ratio and the slope of the best error against h).

A pair is a dict of keys ({"h", "algorithm", "dead_time"}, dead_time None for the scenario's own);
pair_scenario turns it into the scenario of its trials and the rows start with its keys, so a study
over a further key adds it in those two places.
"""
from __future__ import annotations

import csv
import math
import time
from pathlib import Path

import numpy as np

from ...config import scenario
from ...errors import ScenarioError, SimulationError, describe
from ...files import atomic_write
from ...cosim import system
from ...builtin import build as fmus, kinds
from ...sweeps import executors
from ...sweeps.store import canonical
from . import boundary
from ..theory import rig as rig_theory, theory
from ..theory.failures import short_window, window_steps
from ..theory.loop import RIG, loop, plant_model
from ..theory.numerics import BracketSearch

COLUMNS = ("h", "algorithm", "dead_time", "delta_min_observed", "delta_lo", "delta_hi", "delta_min_theory",
           "delta_min_model", "ratio", "ratio_model", "best_max_abs_error", "best_rms_error", "runs",
           "wall_time_s", "status", "error")
REL_TOL = 0.02


def parse_steps(text: str, limit: int | None = None) -> list[float]:
    """'1e-6:1e-3:7' (n log-spaced steps, ends included) or '1e-5,1e-4' into a list of steps; with a
    limit, at most that many finite steps (the CLI's --steps: more is a typo, not a plan)."""
    parts = text.split(":")
    if limit and len(parts) == 3 and parts[2].strip().lstrip("+").isdigit() and int(parts[2]) > limit:
        raise ScenarioError(f"--steps {text}: at most {limit} steps, got N = {int(parts[2])}")
    try:
        if ":" in text:
            lo, hi, n = text.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
            steps = list(np.logspace(math.log10(lo), math.log10(hi), n)) if n > 1 and min(lo, hi) > 0 else [lo, hi][:max(n, 1)]
        else:
            steps = [float(x) for x in text.split(",")]
    except ValueError:
        raise ScenarioError(f"--steps {text}: expected LO:HI:N (log-spaced) or a list like 1e-5,1e-4") from None
    if not steps or any(not h > 0 for h in steps):
        raise ScenarioError(f"--steps {text}: every step must be > 0")
    if limit and (len(steps) > limit or not all(math.isfinite(h) for h in steps)):
        raise ScenarioError(f"--steps {text}: give at most {limit} finite steps > 0")
    return [float(h) for h in steps]


def definition(s) -> dict:
    """What --resume compares: the scenario after `set` (without name and description), the tolerance,
    and the source hash of each built-in FMU (or the file hash of an FMU given by path)."""
    raw = {k: v for k, v in s.raw.items() if k not in ("name", "description")}
    models = {}
    for inst in s.instances:
        if inst.fmu in fmus.BUILTIN:
            models[inst.fmu] = fmus.source_hash(fmus.BUILTIN[inst.fmu])
        elif (Path(s.base_dir) / inst.fmu).is_file():
            models[inst.fmu] = fmus.file_hash(Path(s.base_dir) / inst.fmu)
    return {"scenario": raw, "rel_tol": REL_TOL, "models": models}


def pair_scenario(s, pair: dict):
    """The scenario of a pair's trials (the plant's dead_time set when the pair names one)."""
    tau = pair.get("dead_time")
    extra = () if tau is None else (f"{loop(s, plant_model(s)).plant_name}.dead_time={tau!r}",)
    return boundary.with_step(s, pair["h"], pair["algorithm"], extra)


def window_note(trial) -> str:
    """failures.short_window for a pair's trial scenario: '' when its window holds the chattering rule."""
    m = trial.master
    transient = trial.metrics.transient if trial.metrics is not None else 0.0
    steps = window_steps(m.start_time, m.stop_time, transient, m.step)
    return short_window(steps, theory.delay_of(m.algorithm, m.step, loop(trial, plant_model(trial)).dead_time), m.step)


def theory_task(raw: dict, base_dir: str, pair: dict) -> dict:
    """Worker task: the frozen and the model δ_min of a pair (plain data in and out); for the rig, its
    theory's δ_min (rig_theory.theory_for) as both."""
    started = time.perf_counter()
    try:
        trial = pair_scenario(scenario.parse(raw, base_dir=Path(base_dir)), pair)
        th = rig_theory.theory_for(trial) if plant_model(trial) == RIG else theory.theory_for(trial, model=True)
        result = {"delta_min": th["delta_min"], "delta_min_model": th["delta_min_model"],
                  "dead_time": th["dead_time"]}
        error = None
    except Exception as exc:  # noqa: BLE001 - a failed pair is a result
        result, error = None, describe(exc)
    return {"theory": result, "error": error, "wall_time_s": time.perf_counter() - started}


def trial_task(raw: dict, base_dir: str, fmu_dir: str, pair: dict, delta: float) -> dict:
    """Worker task: one co-simulation at δ; its metrics (a divergence counts as chattering)."""
    started = time.perf_counter()
    try:
        trial = pair_scenario(scenario.parse(raw, base_dir=Path(base_dir)), pair)
        metrics, error = boundary.trial_metrics(trial, delta, Path(fmu_dir)), None
    except Exception as exc:  # noqa: BLE001 - a failed pair is a result
        metrics, error = None, describe(exc)
    return {"metrics": metrics, "error": error, "wall_time_s": time.perf_counter() - started}


def ok_row(pair: dict, th: dict, lo: float, hi: float, runs: int, above: dict, wall: float) -> dict:
    value = math.sqrt(lo * hi)
    return {**pair, "dead_time": th["dead_time"], "delta_min_observed": value, "delta_lo": lo, "delta_hi": hi,
            "delta_min_theory": th["delta_min"], "delta_min_model": th["delta_min_model"],
            "ratio": value / th["delta_min"], "ratio_model": value / th["delta_min_model"],
            "best_max_abs_error": above.get("max_abs_error_after_transient", math.nan),
            "best_rms_error": above.get("rms_error_after_transient", math.nan), "runs": runs,
            "wall_time_s": wall, "status": "ok", "error": ""}


def failed_row(pair: dict, error: str, runs: int = 0, wall: float = math.nan) -> dict:
    tau = pair.get("dead_time")
    return {**{c: math.nan for c in COLUMNS}, **pair, "dead_time": math.nan if tau is None else tau, "runs": runs,
            "wall_time_s": wall, "status": "failed", "error": error}


def _order(r):
    """Rows sorted by algorithm, dead time (in steps), then h; an unknown dead time last."""
    ratio = r["dead_time"] / r["h"]
    return r["algorithm"], ratio if ratio == ratio else math.inf, r["h"]


class _Pair:
    """One pair in progress: its theory, its search, the metrics of its trials."""

    def __init__(self, pair: dict):
        self.pair, self.key = pair, canonical(pair)
        self.theory = self.search = self.row = None
        self.metrics, self.wall, self.outstanding, self.asked = {}, 0.0, 0, False

    def start(self, th: dict):
        self.theory = th
        self.search = BracketSearch(th["delta_min_model"], REL_TOL)

    def idle(self) -> bool:
        return self.row is None and self.search is not None and not self.outstanding

    def record(self, delta: float, metrics: dict, wall: float):
        self.metrics[delta], self.wall = metrics, self.wall + wall
        self.search.record(delta, metrics["chattering"])

    def finish(self) -> dict | None:
        """The ok row once the search is done (None before)."""
        if self.row is None and self.search is not None and self.search.done and not self.outstanding:
            lo, hi = self.search.bracket()
            self.row = ok_row(self.pair, self.theory, lo, hi, len(self.metrics), self.metrics[hi], self.wall)
        return self.row

    def fail(self, error: str) -> dict:
        self.row = failed_row(self.pair, error, len(self.metrics), self.wall)
        return self.row


def run_study(s, steps, algorithms, *, workers=None, scheduler=None, fmu_dir=None, quiet=True,
              store=None, dead_times=None) -> list[dict]:
    """All rows (ok and failed), sorted by algorithm, dead time, then h. The FMUs are built once here,
    before any worker starts. store: a study_store.StudyStore to resume from and write to (None keeps
    nothing). dead_times: a function h -> list of τ [s] (deadtime_report.parse_dead_times), None: the
    scenario's own."""
    from ...progress import bar as progress_bar

    system.plan(s, fmu_dir)
    executors.validate(scheduler, workers)
    fmu_dir = Path(fmu_dir or fmus.default_fmu_dir()).resolve()
    kinds.prepare(s, fmu_dir)
    pairs = [_Pair({"h": h, "algorithm": a, "dead_time": tau}) for a in algorithms for h in steps
             for tau in (dead_times(h) if dead_times else [None])]
    if store is not None:
        _restore(pairs, store)
    todo = [p for p in pairs if p.row is None]
    todo.sort(key=lambda p: p.pair["h"])  # the longest runs first
    if todo:
        executor = executors.make(scheduler, workers, len(todo), inline=True)
        bar = progress_bar(len(pairs), "pair", show=not quiet, initial=len(pairs) - len(todo))
        cancel = True
        try:
            _drive(todo, executor, (s.raw, str(Path(s.base_dir).resolve()), str(fmu_dir)), store, bar,
                   lambda pair: window_note(pair_scenario(s, pair)))
            cancel = False
        finally:
            bar.close()
            executor.close(cancel=cancel)
    return sorted((p.row for p in pairs), key=_order)


def _restore(pairs, store) -> None:
    """Finished pairs take their stored row; the others their stored theory and trials."""
    finished, theories, trials = store.pairs(), store.theory(), store.trials()
    for p in pairs:
        if p.key in finished:
            status, error, row = finished[p.key]
            p.row = row if status == "ok" else failed_row(p.pair, error)
            continue
        if p.key in theories:
            p.start(theories[p.key])
            for delta, _, metrics, wall in trials.get(p.key, ()):
                p.record(delta, metrics, wall)


def _name(pair) -> str:
    tau = pair.get("dead_time")
    return f"h={pair['h']:g} {pair['algorithm']}" + ("" if tau is None else f" dead_time={tau:g}")


def _drive(todo, executor, data, store, bar, note) -> None:
    """Keep the workers busy until every pair has a row; store each result as it arrives. note(pair):
    what to add to a search that found no boundary (a window too short for the chattering rule)."""
    raw, base_dir, fmu_dir = data
    width = max(1, getattr(executor, "workers", 1))
    pending = {}  # future -> (pair, δ or None for the theory)
    waiting = [p for p in todo if p.theory is None]

    def done(p, row):
        if store is not None:
            store.write_pair(p.pair, row["status"], row["error"] or None, row if row["status"] == "ok" else None)
        bar.update(1)

    for p in todo:  # a resumed search may already be finished
        if p.theory is not None and p.finish():
            done(p, p.row)
    while True:
        free = width - len(pending)
        idle = [p for p in todo if p.idle()]
        for p in idle:
            if free <= 0:
                break
            k = 1 if waiting else max(1, free // len(idle))
            try:
                points = p.search.propose(min(k, free))
            except ValueError as exc:  # no boundary within reach of the prediction
                done(p, p.fail(f"{_name(p.pair)}: {exc}{note(p.pair)}"))
                continue
            for delta in points:
                pending[executor.submit(trial_task, raw, base_dir, fmu_dir, p.pair, delta)] = (p, delta)
            p.outstanding, free = len(points), free - len(points)
        while free > 0 and waiting:
            p = waiting.pop(0)
            pending[executor.submit(theory_task, raw, base_dir, p.pair)] = (p, None)
            free -= 1
        if not pending:
            return
        future = next(iter(executor.as_completed(list(pending))))
        p, delta = pending.pop(future)
        try:
            result = future.result()
        except Exception as exc:  # noqa: BLE001 - the executor itself failed (a worker died)
            raise SimulationError(f"boundary: a worker failed ({type(exc).__name__}: {exc}); the finished "
                                  f"pairs and trials are stored, continue with --resume") from None
        if p.row is not None:  # the pair failed meanwhile
            continue
        if result["error"] is not None:
            done(p, p.fail(f"{_name(p.pair)}: {result['error']}"))
            p.outstanding = 0
            continue
        if delta is None:
            if store is not None:
                store.write_theory(p.pair, result["theory"])
            p.wall += result["wall_time_s"]
            p.start(result["theory"])
            continue
        if store is not None:
            store.write_trial(p.pair, delta, result["metrics"]["chattering"], result["metrics"], result["wall_time_s"])
        p.outstanding -= 1
        p.record(delta, result["metrics"], result["wall_time_s"])
        if p.finish():
            done(p, p.row)


def write_csv(rows, path: Path) -> Path:
    with atomic_write(path, newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return Path(path)
