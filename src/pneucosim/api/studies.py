"""The Python API's studies: boundary, design, reference, convergence, laws and valves (the package's
__init__ holds load, run, validate, sweep, export_ssp, build and schema, and re-exports these)."""
from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError
from ..files import FAILED, atomic_write, check_target, mark_failed, staged_folder
from .core import ALGORITHMS, checked, load, refuse_taken


@dataclass(frozen=True)
class BoundaryResult:
    """The δ_min(h) study: one row per (h, algorithm) (analysis.studies.study.COLUMNS), its wall time, the folder."""

    rows: list
    wall_time_s: float
    out_dir: Path | None

    @property
    def failed(self) -> list:
        """The rows of the pairs that failed (status failed), each with its one-line error."""
        return [r for r in self.rows if r["status"] == "failed"]


def boundary(scenario, steps, *, algorithms=ALGORITHMS, set=None, out=None, overwrite=False,  # noqa: A002
             resume=False, workers=None, scheduler=None, progress=False, fmu_dir=None, dead_times=None):
    """Measure δ_min(h) beside the theory for every step in `steps` and algorithm; returns BoundaryResult.

    out: the study folder. Its store (boundary.db) is written there while the study runs, one result
    at a time, and boundary.csv, boundary.png and report.md (and deadtime.png with several dead times)
    when it ends. An existing folder is refused unless overwrite (it is then removed before the study
    starts) or resume (the study in it continues: finished pairs and stored trials are not run
    again). None keeps nothing on disk. workers/scheduler: as for sweep (default: the number of
    cores; one worker runs in this process). dead_times: '0,0.5h,1e-5' (seconds or multiples of h)
    or a list of seconds; None keeps the scenario's plant.dead_time.
    """
    import shutil

    from ..analysis.studies import deadtime_report, report, study
    from ..analysis.studies.study_store import StudyStore
    s = load(scenario, set)
    steps = _steps(steps)
    dead_times = _dead_times(dead_times)
    algorithms = _algorithms(algorithms)
    if resume and out is None:
        raise ScenarioError("resume: needs the out folder of the study to continue")
    if out is not None and not resume:
        refuse_taken(Path(out), overwrite, "boundary.db", "{out}: {folder} exists already and holds a boundary study "
                     "(boundary.db); pass {resume} to continue it, {overwrite} to replace it, or choose another folder")
    units = report.controller_units(checked(s, fmu_dir, analysis=True))  # checked before anything is written
    definition = study.definition(s)
    with tempfile.TemporaryDirectory(prefix="pneucosim-boundary-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        if out is not None and resume:
            store = StudyStore.open(folder / "boundary.db", definition)
            (folder / FAILED).unlink(missing_ok=True)
        else:
            if out is not None and folder.exists():
                shutil.rmtree(folder)
            folder.mkdir(parents=True, exist_ok=True)
            store = StudyStore.create(folder / "boundary.db", definition)
        started = time.perf_counter()
        try:
            rows = study.run_study(s, steps, algorithms, workers=workers, scheduler=scheduler,
                                   fmu_dir=fmu_dir, quiet=not progress, store=store, dead_times=dead_times)
        except BaseException as exc:  # its store stays, for resume=True; the folder says it failed
            if out is not None:
                mark_failed(folder, exc)
            raise
        finally:
            store.close()
        wall = time.perf_counter() - started
        if out is not None:
            ok = [r for r in rows if r["status"] == "ok"]
            first = min((r["dead_time"] / r["h"] for r in ok), default=0.0)
            study.write_csv(rows, folder / "boundary.csv")
            report.figure([r for r in ok if r["dead_time"] / r["h"] == first], folder / "boundary.png",
                          f"{s.name}: smallest chatter-free δ against h", units)
            if deadtime_report.has_dead_times(ok) and deadtime_report.ratio_rows(ok):
                deadtime_report.figure(ok, folder / "deadtime.png", f"{s.name}: δ_min against the actuator dead time")
            report.write(rows, folder / "report.md", s.name, wall, units)
    return BoundaryResult(rows, wall, None if out is None else Path(out))


def _steps(steps) -> list[float]:
    """A '--steps' text ('1e-6:1e-3:7' or '1e-5,1e-4') or a list of steps."""
    from ..analysis.studies import study
    return study.parse_steps(steps) if isinstance(steps, str) else [float(h) for h in steps]


def _algorithms(algorithms) -> tuple:
    bad = [a for a in algorithms if a not in ALGORITHMS]
    if bad or not algorithms:
        raise ScenarioError(f"algorithms: expected some of {', '.join(ALGORITHMS)}, got {list(algorithms)}")
    return tuple(algorithms)


def _dead_times(value):
    """None, a '--dead-times' text or a list of seconds -> None or a function h -> [τ, ...]."""
    from ..analysis.studies import deadtime_report
    if value is None or callable(value):
        return value
    if isinstance(value, str):
        return deadtime_report.parse_dead_times(value)
    return deadtime_report.parse_dead_times(",".join(repr(float(x)) for x in value))


def design(scenario, steps, *, algorithms=ALGORITHMS, dead_times=None, margin=1.2, verify=False,
           set=None, progress=False, fmu_dir=None):  # noqa: A002 - returns analysis.studies.design.Rows, a list of dicts
    """Recommend δ for every step, dead time and algorithm from the time-varying model (no
    co-simulation; analysis/studies/design.py): rows with h, algorithm, dead_time, delta_min, delta_recommended
    = margin·delta_min, predicted_max_abs_error (and predicted_max_abs_S for a sign-law scenario), status.
    verify co-simulates each recommendation and adds chattering and the measured error. A row that fails
    has status failed and its one-line error instead of numbers; the result's .failed lists them."""
    from ..analysis.studies import design as design_mod
    s = load(scenario, set)
    steps, algorithms = _steps(steps), _algorithms(algorithms)
    return design_mod.design(s, steps, algorithms, _dead_times(dead_times), margin, verify, fmu_dir, progress)


def reference(scenario, *, set=None, out=None, overwrite=False, interval=None, plot=True, progress=False,  # noqa: A002
              fmu_dir=None):
    """Solve the loop in continuous time (no sampling) with scipy; returns analysis.studies.reference.ReferenceResult.
    out: writes trace.csv (the co-simulation's columns), scenario.resolved.yaml and figure.png there."""
    from ..analysis.studies import reference as ref
    s = load(scenario, set)
    if out is not None:
        check_target(out, overwrite)
    plan = checked(s, fmu_dir, analysis=True)
    if out is None:
        return ref.solve(s, ref.output_times(s, interval), progress=progress)
    from ..cosim.plots import run_figure
    from ..cosim.results import units_of, write_resolved
    with staged_folder(out, overwrite) as folder:
        write_resolved(folder / "scenario.resolved.yaml", plan)
        result = ref.reference_trace(s, folder / "trace.csv", interval, progress=progress)
        if plot:
            run_figure(folder / "trace.csv", folder / "figure.png", ref.loop(s, ref.plant_model(s)).pieces[0].controller.delta,
                       f"{s.name}: continuous-time reference", units_of(plan))
    return result


def convergence(scenario, steps, *, set=None, out=None, overwrite=False, progress=False, fmu_dir=None):  # noqa: A002
    """Error of the co-simulation against the continuous reference over h, and the fitted order; returns
    analysis.studies.convergence.Convergence (.failed: the steps whose co-simulation failed, with their error).
    out: writes convergence.csv (h, max_abs_y_error [mm], status, error) and convergence.png there."""
    import csv

    from ..analysis.studies import convergence as conv
    s = load(scenario, set)
    steps = _steps(steps)
    conv.check_steps(steps)  # before anything is written
    if out is not None:
        check_target(out, overwrite)
    checked(s, fmu_dir, analysis=True)
    if out is None:
        return conv.convergence(s, steps, fmu_dir=fmu_dir, progress=progress)
    with staged_folder(out, overwrite) as folder:
        result = conv.convergence(s, steps, png=folder / "convergence.png", fmu_dir=fmu_dir, progress=progress)
        with atomic_write(folder / "convergence.csv", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["h", "max_abs_y_error", "status", "error"])
            failed = dict(result.failed)
            writer.writerows((h, e, "failed" if h in failed else "ok", failed.get(h, ""))
                             for h, e in zip(result.steps, result.errors))
    return dataclasses.replace(result, figure=Path(out) / "convergence.png")


@dataclass(frozen=True)
class LawsResult:
    """The laws study: four rows per (h, algorithm, τ) (analysis.studies.lawstudy), the fitted orders,
    the folder (None when nothing was written)."""

    rows: list
    orders: list
    out_dir: Path | None


def laws(scenario, steps, *, algorithms=ALGORITHMS, dead_times="0,0.5h", set=None, out=None,  # noqa: A002
         overwrite=False, progress=False, fmu_dir=None, command=None) -> LawsResult:
    """Compare the sampling-aware laws (implicit, equivalent) with law sat at its measured δ_min over the
    steps, algorithms and dead times (seconds or multiples of h, as for boundary); returns LawsResult.
    out: writes laws.png, laws.json and report.md there (command: the line report.md names)."""
    from ..analysis.studies import lawstudy
    s = load(scenario, set)
    steps, algorithms, taus = _steps(steps), _algorithms(algorithms), _dead_times(dead_times)
    if s.metrics is None:
        raise ScenarioError("laws: the scenario needs a metrics section (its transient sets the window)")
    if out is not None:
        check_target(out, overwrite)  # before the study, so that a taken folder costs nothing
    checked(s, fmu_dir, analysis=True)
    rows = lawstudy.study(s, steps, algorithms, taus, fmu_dir=fmu_dir, progress=progress)
    fitted = lawstudy.orders(rows)
    if out is not None:
        with staged_folder(out, overwrite) as staged:
            lawstudy.write(rows, fitted, staged, f"{s.name}: the control laws against h",
                           command or "pneucosim.laws(...)")
    return LawsResult(rows, fitted, None if out is None else Path(out))




def valves(scenarios, steps, *, algorithms=ALGORITHMS, margin=1.1, set=None, out=None, overwrite=False,  # noqa: A002
           workers=None, fmu_dir=None, progress=False, command="pneucosim.valves(...)") -> list[dict]:
    """The rig's δ_min(h) for each valve-class scenario beside its linear theory and the idealised plant,
    and the errors of a run at margin·δ_min (analysis/studies/valves.py): one row per scenario, step and
    coupling (status failed with the error where a pair fails). out: writes valves.csv, valves.png and
    report.md (with the crossover h_c) there."""
    from ..analysis.studies import valves as study
    loaded = [load(s, set) for s in ([scenarios] if isinstance(scenarios, (str, Path, dict)) else scenarios)]
    steps, algorithms = _steps(steps), _algorithms(algorithms)
    if not margin >= 1.0:
        raise ScenarioError(f"margin: the run's δ is margin·δ_min with margin >= 1, got {margin}")
    if out is not None:
        check_target(Path(out), overwrite)  # before the study runs, not after
    rows = [row for s in loaded for row in study.valve_rows(s, steps, algorithms, margin=margin, workers=workers,
                                                            fmu_dir=fmu_dir, quiet=not progress)]
    if out is not None:
        with staged_folder(out, overwrite) as folder:
            study.write(rows, folder, "the rig: δ_min(h) per valve class beside the idealised plant", command)
    return rows
