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
from dataclasses import dataclass
from pathlib import Path

from ..errors import NoBoundaryError, ScenarioError
from ..files import check_target, staged_folder
from .core import ALGORITHMS, checked, load, refuse_taken  # noqa: F401 - ALGORITHMS is part of the API

def schema(kind: str = "scenario") -> dict:
    """The JSON Schema (draft 2020-12) of the scenario or sweep format, from config/models.py."""
    from ..config import models
    classes = {"scenario": models.ScenarioModel, "sweep": models.SweepModel}
    if kind not in classes:
        raise ScenarioError(f"schema: '{kind}' is not allowed; allowed: {', '.join(classes)}")
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema"}
    return {**out, **classes[kind].model_json_schema()}


def validate(scenario, *, set=None, fmu_dir=None):  # noqa: A002
    """Check a scenario against its FMUs without running it; returns the cosim.system.Plan. Warns when a
    sampling-aware law's range of b/b_hat leaves its stable band (analysis.theory.laws.recommend), and when
    a rig's boundary layer lies below the rig's δ_min (analysis.theory.rig.layer_warning)."""
    import warnings

    from ..analysis.theory import laws as law_bands, loop
    from ..cosim import system
    plan = system.plan(s := load(scenario, set), fmu_dir)
    try:
        advice = law_bands.recommend(s) if _maps_onto(s, loop.PLANT) else None
    except NoBoundaryError as exc:  # the analysis cannot sample this run: say so, the plan stands
        advice = {"warning": str(exc)}
    if advice and "warning" in advice:
        warnings.warn(advice["warning"], stacklevel=2)
    if loop.plant_model(s) == loop.RIG and _maps_onto(s, loop.RIG):
        from ..analysis.theory import rig
        if (warning := rig.layer_warning(s)) is not None:
            warnings.warn(warning, stacklevel=2)
    return plan


def _maps_onto(s, plant: str) -> bool:
    """Whether the analysis maps the scenario onto that built-in plant (analysis.theory.loop: PLANT or RIG)
    and the controller; a controller the FMU would refuse is an error (validate says so)."""
    from ..analysis.theory import loop
    from ..errors import ScenarioError as Unmapped
    try:
        loop.loop(s, plant)
    except loop.Refused:
        raise
    except Unmapped:
        return False
    return True


def run(scenario, *, set=None, out=None, overwrite=False, plot=True, trace=True, progress=False,  # noqa: A002
        fmu_dir=None):
    """Co-simulate one scenario; returns a RunResult (.trace, .metrics, .manifest, .events, .out_dir).

    scenario: a path to a YAML file, a mapping or a Scenario (see load). set: dotted keys applied as
    the CLI's --set, e.g. {"controller.delta": 10, "master.step": 1e-4}. out: the results folder to
    write (trace.csv, metrics.json, manifest.json, events.csv, scenario.resolved.yaml, and figure.png
    unless plot=False); None writes nothing and keeps the trace in memory. overwrite: replace an
    existing out folder whole (else it is refused). trace=False records no trace. progress: a bar on
    stderr when it is a terminal and the run takes more than 2 s. fmu_dir: where the built-in FMUs are
    built and cached (default: the user cache, or $PNEUCOSIM_FMU_DIR).

    The scenario is checked against its FMUs before anything is written (ScenarioError). A run that
    fails after it started raises SimulationError and leaves out marked failed: its partial results,
    manifest.json with status failed, and failed.txt saying why.
    """
    from ..cosim import runner
    s = load(scenario, set)
    if out is None:
        return runner.run(s, None, trace=trace, plot=plot, quiet=not progress, fmu_dir=fmu_dir)
    check_target(out, overwrite)
    plan = checked(s, fmu_dir)
    with staged_folder(out, overwrite) as folder:
        result = runner.run(s, folder, trace=trace, plot=plot, quiet=not progress, fmu_dir=fmu_dir, plan=plan)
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


def sweep(sweep_file, *, out=None, overwrite=False, resume=False, workers=None, scheduler=None, progress=False,
          fmu_dir=None):
    """Run a sweep file (a path, or a sweeps.spec.Sweep already read) on a local process pool or on Dask
    (scheduler 'local' or an address); returns SweepResult. out: the sweep folder (sweep.db, sweep.csv, heatmaps); None runs in a
    temporary folder that is removed (no files, no heatmaps). An existing out is refused unless resume
    (continue its store) or overwrite (replace it whole, once every point is checked)."""
    import shutil

    from ..analysis.studies.overlay import theory_line
    from ..sweeps import run as sweep_run
    from ..sweeps import spec as sweep_spec
    spec = sweep_file if isinstance(sweep_file, sweep_spec.Sweep) else sweep_spec.read(Path(sweep_file))
    if out is not None and not resume:
        refuse_taken(Path(out), overwrite, "sweep.db", "{out}: {store}: a sweep store already exists here; pass "
                     "{resume} to continue it, {overwrite} to replace the folder, or choose another folder")
    with tempfile.TemporaryDirectory(prefix="pneucosim-sweep-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        replace = (lambda: shutil.rmtree(folder)) if out is not None and overwrite and folder.exists() else None
        done = sweep_run.run(spec, folder, resume=resume, workers=workers, scheduler=scheduler,
                             quiet=not progress, fmu_dir=fmu_dir, overlay=theory_line if out is not None else None,
                             figures=out is not None, before_writing=replace)
    return SweepResult(done.rows, done.counts, done.total, done.ran, done.wall_time_s,
                       done.figures if out is not None else (), None if out is None else Path(out))


def export_ssp(scenario, out, *, set=None, overwrite=False, fmu_dir=None) -> Path:  # noqa: A002
    """Write the scenario's system as an SSP 1.0 archive at `out` (an existing file is refused unless
    overwrite); returns its path (docs/ssp.md)."""
    from ..export import ssp
    return ssp.export(load(scenario, set), Path(out), fmu_dir, overwrite=overwrite)


def build(out=None, *, kind="auto", force=False, standalone=True, native=False, fmi=2) -> list[Path]:
    """Build the built-in FMUs; returns their paths. kind: "native" (C, FMI version fmi 2 or 3), "python"
    (pythonfmu, FMI 2.0; standalone: with the loaders that non-Python hosts need) or "auto" (native where
    a C compiler exists, else python; native=True is kind="native"). out: a folder that then holds the
    FMUs alone (their build records inside them); None: the FMU cache, where runs look for that kind
    (builtin.kinds.build_all), so an explicit build never makes `auto` runs take the slower kind."""
    from ..builtin import kinds, stamps
    paths = kinds.build_all(out, kind="native" if native else kind, force=force, standalone=standalone, fmi=fmi)
    return stamps.seal(paths) if out is not None else paths


from .studies import (BoundaryResult, LawsResult, boundary, convergence, design, laws,  # noqa: E402,F401
                      reference, valves)
