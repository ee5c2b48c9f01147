"""One run: scenario -> plan -> execution with observers -> results folder.

    out/trace.csv               time + recorded variables (decimated to output.interval)
    out/events.csv              requested and applied time of every event
    out/metrics.json            the online metrics (see metrics.py), steps, wall_time_s
    out/scenario.resolved.yaml  the scenario after overrides and defaults
    out/manifest.json           versions, FMU hashes, git commit, times, steps, status
    out/figure.png              y and ym, e, u, S/δ against time

A failed or interrupted run keeps everything written so far (the partial trace, the error in
manifest.json, whose status is ok, failed or interrupted) and re-raises the error; an interrupted run
draws no figure, to stop at once. A run that an FMU asked to end early (master.py) is no failure: its
status is stopped and manifest.json's stopped_by (and a row of events.csv) say which instance and when.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timezone
from functools import cached_property
from pathlib import Path

from .system import plan as make_plan
from .events import EventApplier, SignalDriver
from .master import Execution
from .metrics import MetricsObserver
from .observer import Observer
from .recorder import Recorder, decimation, read_trace, structured
from .results import manifest, units_of, write_json, write_resolved


@dataclass
class RunResult:
    """What one run gives: the folder (None when nothing was written), metrics.json's values, the
    manifest, the events' log, and the trace as a numpy structured array ('time' and the recorded
    variables, as trace.csv; None when the run recorded no trace)."""

    out_dir: Path | None
    metrics: dict
    manifest: dict
    events: list
    recorder: Recorder | None = field(default=None, repr=False)

    @cached_property
    def trace(self):
        """Read on first access when it is in out_dir/trace.csv (a long trace costs memory only when asked)."""
        if self.recorder is None:
            return None
        if self.recorder.memory is not None or self.out_dir is None:
            return self.recorder.trace()
        path = self.out_dir / "trace.csv"
        return structured(*read_trace(path), getattr(self.recorder, "dtypes", None)) if path.exists() else None

    @property
    def stopped_by(self) -> dict | None:
        """{"instance", "time", "step"} when an FMU asked to end the simulation early, else None."""
        return self.manifest.get("stopped_by")


class Progress(Observer):
    """A bar over the steps that appears only when a run takes more than 2 s, on a terminal (progress.bar)."""

    def post_init(self, ex, t):
        from ..progress import bar
        self.every = max(1, ex.grid.n // 200)
        self.bar = bar(ex.grid.n, "step")

    def post_step(self, ex, k, t):
        if k % self.every == 0:
            self.bar.update(k - self.bar.n)

    def post_block(self, ex, block):
        self.bar.update(block.k1 - self.bar.n)

    def post_terminate(self, ex, error):
        if getattr(self, "bar", None):
            self.bar.close()


def run(scenario, out_dir: Path | None, *, trace=True, plot=True, quiet=True, fmu_dir=None, plan=None) -> RunResult:
    """Run a validated scenario. With out_dir None nothing is written: the metrics (and, with trace, the
    trace kept in memory) are returned. plan: the scenario's cosim.system.Plan when the caller made it
    already (to check the input before it created out_dir)."""
    plan = plan or make_plan(scenario, fmu_dir)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_resolved(out_dir / "scenario.resolved.yaml", plan)
    events = EventApplier()
    observers = [SignalDriver(), events]
    metrics = MetricsObserver() if scenario.metrics is not None else None
    observers += [metrics] if metrics else []
    recorder = None
    if trace:
        recorder = Recorder(None if out_dir is None else out_dir / "trace.csv",
                            decimation(scenario.output.interval, scenario.master.step))
        observers.append(recorder)
    if not quiet:
        observers.append(Progress())
    started = datetime.now(timezone.utc)
    execution = Execution(plan, observers)
    error = None
    try:
        execution.run()
    except BaseException as exc:  # also KeyboardInterrupt: the manifest says "interrupted"
        error = exc
        raise
    finally:
        values = metrics.result() if metrics and hasattr(metrics, "online") else {}
        values.update(steps=execution.k, wall_time_s=execution.wall_time)
        interrupted = isinstance(error, KeyboardInterrupt)
        info = manifest(plan, started, execution, None if error is None else str(error) or type(error).__name__,
                        status="interrupted" if interrupted else None)
        if out_dir is not None:
            write_json(out_dir / "metrics.json", values)
            write_json(out_dir / "manifest.json", info)
            events.write(out_dir / "events.csv")
            if plot and trace and not interrupted and (out_dir / "trace.csv").exists():
                _figure(plan, out_dir)
    return RunResult(out_dir, values, info, events.log, recorder)


def _figure(plan, out_dir):
    from .plots import run_figure
    s = plan.scenario
    delta = None
    if s.metrics is not None:
        ref = s.metrics.boundary
        delta = dict(plan.parameters[ref[0]]).get(ref[1], plan.infos[ref[0]].variables[ref[1]].start)
        delta = float(delta) if delta is not None else None
    run_figure(out_dir / "trace.csv", out_dir / "figure.png", delta, f"{s.name}: {s.master.algorithm}, h = {s.master.step:g} s",
               units_of(plan))
