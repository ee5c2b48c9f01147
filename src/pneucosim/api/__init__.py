"""The Python API: one function per job, in the style of fmpy.simulate_fmu. The CLI calls these.

    result = pneucosim.run("scenarios/quickstart.yaml", set={"controller.delta": 10})
    result.trace      # numpy structured array: 'time' and the recorded variables
    result.metrics    # dict, as metrics.json

A scenario argument is a path to a YAML file, a mapping (the file's content) or a validated
config.scenario.Scenario; `set` is a mapping of dotted keys to values ({"master.step": 1e-4}), applied
as `--set` is. Without `out=` a job writes no files and returns its results; with `out=` it writes the
folder exactly as the CLI does. Errors are the domain errors of errors.py (ScenarioError for bad input,
SimulationError for a failed run): nothing here prints or exits. A study or sweep whose pairs, rows,
steps or points fail one by one returns them instead, each with its one-line error: `result.failed`
lists them (empty when none failed), and the CLI then exits 1.
"""
from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .config import overrides, yamlio
from .config import scenario as scenario_mod
from .config.scenario import Scenario
from .errors import ScenarioError
from .files import atomic_write, check_target, staged_folder

ALGORITHMS = ("gauss-seidel", "jacobi")


def load(scenario, set: dict | None = None) -> Scenario:  # noqa: A002 - the keyword users know from --set
    """A validated Scenario from a path, a mapping or a Scenario, with the dotted keys of `set` applied."""
    values = dict(set or {})
    if isinstance(scenario, Scenario):
        return scenario_mod.with_values(scenario, values) if values else scenario
    if isinstance(scenario, (str, Path)):
        path = Path(scenario)
        return _with(yamlio.load(path), values, default_name=path.stem, base_dir=path.parent)
    if isinstance(scenario, dict):
        return _with(scenario, values)
    raise ScenarioError(f"scenario: expected a path, a mapping or a Scenario, got {type(scenario).__name__}")


def _with(raw, values, **where) -> Scenario:
    for key, value in values.items():
        raw = overrides.set_path(raw, key, value)
    return scenario_mod.parse(raw, **where)


def schema(kind: str = "scenario") -> dict:
    """The JSON Schema (draft 2020-12) of the scenario or sweep format, from config/models.py."""
    from .config import models
    classes = {"scenario": models.ScenarioModel, "sweep": models.SweepModel}
    if kind not in classes:
        raise ScenarioError(f"schema: '{kind}' is not allowed; allowed: {', '.join(classes)}")
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema"}
    return {**out, **classes[kind].model_json_schema()}


def validate(scenario, *, set=None, fmu_dir=None):  # noqa: A002
    """Check a scenario against its FMUs without running it; returns the fmi.system.Plan. Warns when a
    sampling-aware law's range of b/b_hat leaves its stable band (analysis.theory.laws.recommend)."""
    import warnings

    from .analysis.theory import laws
    from .fmi import system
    plan = system.plan(s := load(scenario, set), fmu_dir)
    advice = laws.recommend(s) if _is_standard_loop(s) else None
    if advice and "warning" in advice:
        warnings.warn(advice["warning"], stacklevel=2)
    return plan


def _is_standard_loop(s) -> bool:
    """Whether the analysis maps the scenario onto the one plant and controller it knows."""
    from .analysis.theory import loop
    from .errors import ScenarioError as Unmapped
    try:
        loop.loop(s)
    except loop.Refused:  # the controller FMU would refuse the parameters: validate says so
        raise
    except Unmapped:
        return False
    return True


def run(scenario, *, set=None, out=None, overwrite=False, plot=True, trace=True, progress=False,  # noqa: A002
        fmu_dir=None):
    """Co-simulate one scenario; returns cosim.runner.RunResult (trace, metrics, manifest, events).

    out: the results folder to write (trace.csv, metrics.json, manifest.json, events.csv,
    scenario.resolved.yaml, figure.png unless plot=False), staged beside it and renamed into place when
    the run ends, also when it fails (files.staged_folder); an existing folder is refused unless
    overwrite. None writes nothing and keeps the trace in memory. trace=False records no trace.
    """
    from .cosim import runner
    s = load(scenario, set)
    if out is None:
        return runner.run(s, None, trace=trace, plot=plot, quiet=not progress, fmu_dir=fmu_dir)
    with staged_folder(out, overwrite) as folder:
        result = runner.run(s, folder, trace=trace, plot=plot, quiet=not progress, fmu_dir=fmu_dir)
    return dataclasses.replace(result, out_dir=Path(out))


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep invocation: every stored row (grid point, status, error, metrics), counts by
    status, how many points ran now, the wall time, the heatmaps written and the folder (None if not kept)."""

    rows: list
    counts: dict
    total: int
    ran: int
    wall_time_s: float
    figures: tuple
    out_dir: Path | None

    @property
    def failed(self) -> list:
        """The rows with status failed, each with its one-line error (diverged points are results)."""
        return [r for r in self.rows if r["status"] == "failed"]


def sweep(sweep_file, *, out=None, resume=False, workers=None, scheduler=None, progress=False, fmu_dir=None):
    """Run a sweep file (a path, or a sweeps.spec.Sweep already read) on a local process pool or on Dask
    (scheduler 'local' or an address); returns SweepResult. out: the sweep folder (sweep.db, sweep.csv, heatmaps); None runs in a
    temporary folder that is removed (no files, no heatmaps). resume continues the store in out."""
    from .analysis.studies.overlay import theory_line
    from .sweeps import run as sweep_run
    from .sweeps import spec as sweep_spec
    spec = sweep_file if isinstance(sweep_file, sweep_spec.Sweep) else sweep_spec.read(Path(sweep_file))
    with tempfile.TemporaryDirectory(prefix="pneucosim-sweep-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        done = sweep_run.run(spec, folder, resume=resume, workers=workers, scheduler=scheduler,
                             quiet=not progress, fmu_dir=fmu_dir, overlay=theory_line if out is not None else None,
                             figures=out is not None)
    return SweepResult(done.rows, done.counts, done.total, done.ran, done.wall_time_s,
                       done.figures if out is not None else (), None if out is None else Path(out))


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

    from .analysis.studies import deadtime_report, report, study
    from .analysis.studies.study_store import StudyStore
    s = load(scenario, set)
    steps = _steps(steps)
    dead_times = _dead_times(dead_times)
    algorithms = _algorithms(algorithms)
    if resume and out is None:
        raise ScenarioError("--resume: needs the --out folder of the study to continue")
    definition = study.definition(s)
    with tempfile.TemporaryDirectory(prefix="pneucosim-boundary-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        if out is not None and resume:
            store = StudyStore.open(folder / "boundary.db", definition)
        else:
            if out is not None:
                check_target(folder, overwrite)  # before the study runs, not after
                if folder.exists():
                    shutil.rmtree(folder)
            folder.mkdir(parents=True, exist_ok=True)
            store = StudyStore.create(folder / "boundary.db", definition)
        started = time.perf_counter()
        try:
            rows = study.run_study(s, steps, algorithms, workers=workers, scheduler=scheduler,
                                   fmu_dir=fmu_dir, quiet=not progress, store=store, dead_times=dead_times)
        finally:
            store.close()
        wall = time.perf_counter() - started
        if out is not None:
            ok = [r for r in rows if r["status"] == "ok"]
            first = min((r["dead_time"] / r["h"] for r in ok), default=0.0)
            study.write_csv(rows, folder / "boundary.csv")
            report.figure([r for r in ok if r["dead_time"] / r["h"] == first], folder / "boundary.png",
                          f"{s.name}: smallest chatter-free δ against h")
            if deadtime_report.has_dead_times(ok) and deadtime_report.ratio_rows(ok):
                deadtime_report.figure(ok, folder / "deadtime.png", f"{s.name}: δ_min against the actuator dead time")
            report.write(rows, folder / "report.md", s.name, wall)
    return BoundaryResult(rows, wall, None if out is None else Path(out))


def _steps(steps) -> list[float]:
    """A '--steps' text ('1e-6:1e-3:7' or '1e-5,1e-4') or a list of steps."""
    from .analysis.studies import study
    return study.parse_steps(steps) if isinstance(steps, str) else [float(h) for h in steps]


def _algorithms(algorithms) -> tuple:
    bad = [a for a in algorithms if a not in ALGORITHMS]
    if bad or not algorithms:
        raise ScenarioError(f"algorithms: expected some of {', '.join(ALGORITHMS)}, got {list(algorithms)}")
    return tuple(algorithms)


def _dead_times(value):
    """None, a '--dead-times' text or a list of seconds -> None or a function h -> [τ, ...]."""
    from .analysis.studies import deadtime_report
    if value is None or callable(value):
        return value
    if isinstance(value, str):
        return deadtime_report.parse_dead_times(value)
    return deadtime_report.parse_dead_times(",".join(repr(float(x)) for x in value))


def design(scenario, steps, *, algorithms=ALGORITHMS, dead_times=None, margin=1.2, verify=False,
           set=None, fmu_dir=None):  # noqa: A002 - returns analysis.studies.design.Rows, a list of dicts
    """Recommend δ for every step, dead time and algorithm from the time-varying model (no
    co-simulation; analysis/studies/design.py): rows with h, algorithm, dead_time, delta_min, delta_recommended
    = margin·delta_min, predicted_max_abs_error (and predicted_max_abs_S for a sign-law scenario), status.
    verify co-simulates each recommendation and adds chattering and the measured error. A row that fails
    has status failed and its one-line error instead of numbers; the result's .failed lists them."""
    from .analysis.studies import design as design_mod
    s = load(scenario, set)
    steps, algorithms = _steps(steps), _algorithms(algorithms)
    return design_mod.design(s, steps, algorithms, _dead_times(dead_times), margin, verify, fmu_dir)


def reference(scenario, *, set=None, out=None, overwrite=False, interval=None, plot=True, fmu_dir=None):  # noqa: A002
    """Solve the loop in continuous time (no sampling) with scipy; returns analysis.studies.reference.ReferenceResult.
    out: writes trace.csv (the co-simulation's columns), scenario.resolved.yaml and figure.png there."""
    from .analysis.studies import reference as ref
    from .fmi import system
    s = load(scenario, set)
    plan = system.plan(s, fmu_dir)
    if out is None:
        return ref.solve(s, ref.output_times(s, interval))
    from .cosim.plots import run_figure
    from .cosim.results import write_resolved
    with staged_folder(out, overwrite) as folder:
        write_resolved(folder / "scenario.resolved.yaml", plan)
        result = ref.reference_trace(s, folder / "trace.csv", interval)
        if plot:
            run_figure(folder / "trace.csv", folder / "figure.png", ref.loop(s).pieces[0].controller.delta,
                       f"{s.name}: continuous-time reference")
    return result


def convergence(scenario, steps, *, set=None, out=None, overwrite=False, fmu_dir=None):  # noqa: A002
    """Error of the co-simulation against the continuous reference over h, and the fitted order; returns
    analysis.studies.convergence.Convergence (.failed: the steps whose co-simulation failed, with their error).
    out: writes convergence.csv (h, max_abs_y_error, status, error) and convergence.png there."""
    import csv

    from .analysis.studies import convergence as conv
    s = load(scenario, set)
    steps = _steps(steps)
    conv.check_steps(steps)  # before anything is written
    if out is None:
        return conv.convergence(s, steps, fmu_dir=fmu_dir)
    with staged_folder(out, overwrite) as folder:
        result = conv.convergence(s, steps, png=folder / "convergence.png", fmu_dir=fmu_dir)
        with atomic_write(folder / "convergence.csv", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["h", "max_abs_y_error", "status", "error"])
            failed = dict(result.failed)
            writer.writerows((h, e, "failed" if h in failed else "ok", failed.get(h, ""))
                             for h, e in zip(result.steps, result.errors))
    return dataclasses.replace(result, figure=Path(out) / "convergence.png")


def export_ssp(scenario, out, *, set=None, fmu_dir=None) -> Path:  # noqa: A002
    """Write the scenario's system as an SSP 1.0 archive at `out`; returns its path (docs/ssp.md)."""
    from .fmi import ssp
    return ssp.export(load(scenario, set), Path(out), fmu_dir)


def build(out=None, *, force=False, standalone=True, native=False, fmi=2) -> list[Path]:
    """Build the built-in FMUs into out (default: fmi.build.default_fmu_dir()); returns their paths:
    native FMUs in C of FMI version 2 or 3, else pythonfmu FMUs (FMI 2.0; standalone: with the loaders)."""
    from .fmi import kinds
    return kinds.build_all(out, kind="native" if native else "python", force=force, standalone=standalone, fmi=fmi)
