"""Running a checked sweep: the points missing from the store, on a local pool or Dask.

Each point is one co-simulation without trace, run by executors.run_point in a worker; only the
parent writes, one row per finished point (store.py), so a sweep stopped at any moment loses at
most the points in flight. sweep.csv and the heatmaps are written at the end of every invocation.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError, SimulationError
from ..config import scenario
from ..builtin import build as fmus, kinds
from . import executors
from .spec import Sweep, check
from .store import Store, canonical


@dataclass(frozen=True)
class Outcome:
    out_dir: Path
    total: int
    ran: int
    counts: dict
    wall_time_s: float
    figures: tuple
    rows: list  # every stored point (store.Store.rows), as read when the sweep ended


def run(sweep: Sweep, out_dir: Path, *, resume=False, workers=None, scheduler=None, quiet=False,
        fmu_dir=None, overlay=None, figures=True, before_writing=None) -> Outcome:
    """Check every point, then run the missing ones; sweep.db, sweep.csv and heatmaps in out_dir.

    overlay: the curve drawn over each heatmap (see heatmaps.sweep_heatmaps), e.g. the theory line.
    figures: False draws no heatmaps (matplotlib takes seconds, serially after the points).
    before_writing: called once every point and option is checked, before anything is written (the
    API's overwrite removes the old folder there).
    """
    started = time.perf_counter()
    points = check(sweep, fmu_dir)
    executors.validate(scheduler, workers)
    if before_writing is not None:
        before_writing()
    out_dir = Path(out_dir)
    db = out_dir / "sweep.db"
    created = not (resume and db.exists())
    if created:
        out_dir.mkdir(parents=True, exist_ok=True)
    store = Store.create(db, sweep.definition(), sweep.keys) if created else Store.open(db, sweep.definition())
    todo, discard = [], False
    try:
        done = store.done()
        todo = sorted((p for p in points if canonical(p.point) not in done), key=lambda p: -p.cost)
        if todo:
            _dispatch(sweep, todo, store, len(points), scheduler, workers, quiet, fmu_dir)
    except ScenarioError:  # the executor could not start: leave no empty new store behind
        discard = created and not store.done()
        raise
    finally:
        if discard:
            store.discard()
        else:
            store.export_csv(out_dir / "sweep.csv")
            counts, rows = store.counts(), store.rows()
            store.close()
    drawn = ()
    if figures:
        from .heatmaps import sweep_heatmaps
        from .spec import key_units
        drawn = sweep_heatmaps(sweep, rows, out_dir, overlay, key_units(sweep, fmu_dir) if sweep.heatmap else None)
    return Outcome(out_dir, len(points), len(todo), counts, time.perf_counter() - started, tuple(drawn),
                   rows)


def _dispatch(sweep, todo, store, total, scheduler, workers, quiet, fmu_dir):
    """Submit every point, store each result as it completes; Ctrl-C stops the workers at once."""
    from ..progress import bar as progress_bar
    fmu_dir = Path(fmu_dir or fmus.default_fmu_dir()).resolve()
    # in the parent, before any worker needs them (points of another FMU kind build on demand)
    kinds.prepare(scenario.parse(sweep.scenario_raw(todo[0].point), base_dir=sweep.base_dir), fmu_dir)
    executor = executors.make(scheduler, workers, len(todo))
    bar = progress_bar(total, "point", show=not quiet, initial=total - len(todo), smoothing=0.1)
    counts, cancel = store.counts(), True
    try:
        base_dir = str(sweep.base_dir.resolve())
        futures = {executor.submit(executors.run_point, p.raw, base_dir, str(fmu_dir)): p for p in todo}
        for future in executor.as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 - the executor itself failed (a worker died)
                raise SimulationError(
                    f"sweep: a worker failed ({type(exc).__name__}: {exc}); the finished points are "
                    f"stored, continue with --resume") from None
            store.write(futures[future].idx, futures[future].point, **result)
            counts[result["status"]] += 1
            bar.set_postfix(failed=counts["failed"], diverged=counts["diverged"], refresh=False)
            bar.update(1)
        cancel = False
    finally:
        bar.close()
        executor.close(cancel=cancel)
