"""The results folder of a run: resolved scenario, manifest and metrics, written as JSON/YAML."""
from __future__ import annotations

import json
import platform
import subprocess
import sys
from dataclasses import asdict
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

from ..config.scenario import to_dict
from ..config.yamlio import dump
from ..files import write_text
from ..builtin.build import file_hash
from .recorder import decimation

PACKAGES = ("pneucosim", "fmpy", "pythonfmu", "numpy", "scipy", "PyYAML", "matplotlib")


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_commit() -> str | None:
    """The commit of the pneucosim checkout, if it is one."""
    try:
        proc = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                              cwd=Path(__file__).resolve().parent)
        return proc.stdout.strip() or None if proc.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def write_json(path: Path, data) -> None:
    write_text(path, json.dumps(data, indent=2, default=str) + "\n")


def manifest(plan, started: datetime, execution, error: str | None, status: str | None = None) -> dict:
    """status: ok without an error, else failed unless given (interrupted); stopped when an FMU asked to
    end the simulation (stopped_by: which instance, at which time and step; None otherwise)."""
    grid = execution.grid
    stopped = getattr(execution, "stopped", None)
    return {
        "scenario": plan.scenario.name,
        "started": started.isoformat(timespec="seconds"),
        "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": execution.wall_time,
        "status": status or ("failed" if error is not None else "stopped" if stopped else "ok"),
        "error": error,
        "stopped_by": stopped,
        "algorithm": plan.scenario.master.algorithm,
        "order": list(plan.order),
        "loop": execution.loop,  # "compiled" or "python" (cosim/master.py), None when the run did not start
        "step": grid.h,
        "steps_planned": grid.n,
        "steps_done": execution.k,
        "end_time": grid.time(execution.k),
        "last_step": grid.step(grid.n - 1),
        "output_interval": decimation(plan.scenario.output.interval, grid.h) * grid.h,
        "filled_parameters": plan.filled or {},
        "units": trace_units(plan),  # trace.csv's column -> unit (as the FMUs declare them; "1": none)
        "metric_units": metric_units(plan),  # metrics.json's key -> unit  # e.g. controller.loop_delay from the coupling and dead time
        "fmus": {name: {"path": str(info.path), "kind": info.kind, "fmi_version": info.fmi_version,
                        "sha256": file_hash(info.path), "guid": info.guid, **hosting(name, info, execution)}
                 for name, info in plan.infos.items()},
        "versions": versions(),
        "platform": platform.platform(),
        "command": sys.argv,
        "git_commit": git_commit(),
    }


def hosting(name: str, info, execution) -> dict:
    """How the run hosted the FMU: its interface and, for Model Exchange, the solver's settings and the
    events the master handled (by kind; fmi/exchange.py)."""
    if info.interface != "model-exchange":
        return {"interface": info.interface}
    instances = getattr(getattr(execution, "system", None), "instances", {})
    events = getattr(instances.get(name), "events", None)
    return {"interface": info.interface, "solver": asdict(info.solver), "events": events}


NO_UNIT = "1"  # a variable whose FMU declares no unit (u, w, F, d: in command units, docs/model.md)


def units_of(plan) -> dict:
    """'instance.variable' -> its unit as its FMU's model description declares it (NO_UNIT where it
    declares none), and 'time' -> 's'; a trace's 'name:min' and 'name:max' take name's (unit_of)."""
    out = {"time": "s"}
    for inst, info in plan.infos.items():
        out.update({f"{inst}.{name}": var.unit or NO_UNIT for name, var in info.variables.items()})
    return out


def unit_of(units: dict, column: str) -> str:
    """The unit of a trace column (an envelope's ':min'/':max' has its variable's), NO_UNIT if unknown."""
    return units.get(column.split(":", 1)[0], NO_UNIT)


def trace_units(plan) -> dict:
    """Each column of the run's trace.csv (time, the recorded variables, the envelopes) -> its unit."""
    s, units = plan.scenario, units_of(plan)
    names = ["time", *(".".join(r) for r in plan.recorded),
             *(f"{'.'.join(r)}:{side}" for r in s.output.envelope for side in ("min", "max"))]
    return {n: unit_of(units, n) for n in names}


def metric_units(plan) -> dict:
    """metrics.json's numbers -> their units, from the units of the error, command and surface signals
    (chattering and the other flags are true/false and have none)."""
    out = {"steps": NO_UNIT, "wall_time_s": "s"}
    m = plan.scenario.metrics
    if m is None:
        return out
    units = units_of(plan)
    e, u, S = (units.get(".".join(ref), NO_UNIT) for ref in (m.error, m.command, m.surface))
    return {"max_abs_error": e, "max_abs_error_after_transient": e, "rms_error_after_transient": e,
            "tv_u_per_s": "1/s" if u == NO_UNIT else f"{u}/s", "s_sign_change_rate": "1/step",
            "max_abs_S_over_delta": NO_UNIT, "max_abs_S": S, "s_burst_sign_changes": NO_UNIT, **out}


def write_resolved(path: Path, plan) -> None:
    data = to_dict(plan.scenario)
    data["master"]["order"] = list(plan.order)
    data["output"]["variables"] = [".".join(r) for r in plan.recorded]
    write_text(path, dump(data))
