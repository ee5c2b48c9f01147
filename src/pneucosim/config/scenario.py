"""Scenario files: YAML -> models.ScenarioModel (pydantic) -> frozen dataclasses the code reads.

The format, its checks and its JSON Schema are the models (models.py); the first validation error
becomes one ScenarioError line (checks.from_validation_error). Dotted overrides, --set, are
overrides.py. Structure only is checked here (keys, types, ranges). Names of variables are checked against the
FMUs' model descriptions when the system is assembled (system.py), with the same one-line messages.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..errors import ScenarioError
from . import checks as v
from . import models
from .models import ALGORITHMS, METRIC_SIGNALS  # noqa: F401 (API)
from .overrides import SECTIONS, apply_override, parse_override, set_path  # noqa: F401 (API)
from .signals import KINDS, make_block_signal, make_signal
from .yamlio import load


@dataclass(frozen=True)
class Master:
    algorithm: str = "gauss-seidel"
    order: tuple[str, ...] | None = None  # None: discrete-output instances first, then fmus order
    step: float = 1.0e-3
    start_time: float = 0.0
    stop_time: float = 1.0
    fmu_kind: str = "auto"  # the built-in models' FMU kind for the whole run (instances may differ)
    fmi_version: Any = "auto"  # the built-in models' FMI version: "auto", 2 or 3 (builtin/kinds.py)


@dataclass(frozen=True)
class Instance:
    name: str
    fmu: str
    parameters: tuple[tuple[str, Any], ...] = ()
    kind: str = "auto"  # of a built-in model: auto, native (C) or python (pythonfmu); see builtin/kinds.py
    fmi_version: Any = "auto"  # of a built-in model: "auto", 2 or 3 (FMI 3.0: native only)
    interface: str = "auto"  # auto, co-simulation or model-exchange (cosim/system.py chooses for auto)
    solver: tuple[tuple[str, Any], ...] | None = None  # a model-exchange unit's integrator settings (fmi.model.Solver)


@dataclass(frozen=True)
class Signal:
    target: tuple[str, str]
    spec: tuple[tuple[str, Any], ...]

    def function(self):
        return make_signal(dict(self.spec), "signals")

    def block_function(self):
        return make_block_signal(dict(self.spec), "signals")


@dataclass(frozen=True)
class Event:
    time: float
    set: tuple[tuple[tuple[str, str], Any], ...]


@dataclass(frozen=True)
class Output:
    interval: float | None = None  # None: max(h, 1 ms), rounded to a multiple of h
    variables: tuple[tuple[str, str], ...] | None = None  # None: every output of every instance
    envelope: tuple[tuple[str, str], ...] = ()  # also record per-row min and max of these


@dataclass(frozen=True)
class Metrics:
    transient: float = 0.0
    error: tuple[str, str] = ("controller", "e")
    command: tuple[str, str] = ("controller", "u")
    surface: tuple[str, str] = ("controller", "S")
    boundary: tuple[str, str] = ("controller", "delta")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    master: Master
    instances: tuple[Instance, ...]
    connections: tuple[tuple[tuple[str, str], tuple[str, str]], ...]
    signals: tuple[Signal, ...] = ()
    events: tuple[Event, ...] = ()
    output: Output = field(default_factory=Output)
    metrics: Metrics | None = field(default_factory=Metrics)
    base_dir: Path = Path(".")
    raw: Any = field(default=None, compare=False, repr=False)  # the validated source mapping
    model: Any = field(default=None, compare=False, repr=False)  # its models.ScenarioModel

    def instance(self, name: str) -> Instance:
        return next(i for i in self.instances if i.name == name)


def read(path: Path, overrides: list[str] = ()) -> Scenario:
    """Load a scenario file, apply `KEY=VALUE` overrides, validate."""
    path = Path(path)
    raw = load(path)
    for item in overrides:
        raw = apply_override(raw, item)
    return parse(raw, default_name=path.stem, base_dir=path.parent)


def with_values(s: Scenario, values: dict) -> Scenario:
    """A copy of a validated scenario with dotted keys set (as with --set), validated again."""
    raw = s.raw
    for key, value in values.items():
        raw = set_path(raw, key, value)
    return parse(raw, default_name=s.name, base_dir=s.base_dir)


def parse(raw, default_name: str = "scenario", base_dir: Path = Path(".")) -> Scenario:
    """Validate a scenario mapping (models.ScenarioModel) into a Scenario."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario: expected a mapping at the top level, got {v.type_name(raw)}")
    try:
        model = models.ScenarioModel.model_validate(raw)
    except ValidationError as exc:
        raise v.from_validation_error(exc, "scenario", tuple(KINDS)) from None
    if model.name is None:
        v.file_name(default_name, "name")
    return _scenario(model, default_name, Path(base_dir), raw)


def _split(ref: str) -> tuple[str, str]:
    instance, _, variable = ref.partition(".")
    return instance, variable


def _instance(name: str, i, m) -> Instance:
    kind, fmi = i.kind or m.fmu_kind, i.fmi_version or m.fmi_version
    if kind == "python" and fmi == 3:
        where = f"fmus.{name}" if i.kind == "python" or i.fmi_version == 3 else "master"
        raise ScenarioError(f"{where}: fmi_version 3 needs kind native or auto; the pythonfmu FMUs are FMI 2.0 only")
    solver = None if i.solver is None else tuple(i.solver.model_dump().items())
    return Instance(name, i.fmu, tuple(i.parameters.items()), kind, fmi, i.interface, solver)


def _scenario(model: models.ScenarioModel, default_name: str, base_dir: Path, raw) -> Scenario:
    m, out, met = model.master, model.output, model.metrics
    return Scenario(
        name=model.name if model.name is not None else default_name,
        description=model.description,
        master=Master(m.algorithm, None if m.order is None else tuple(m.order), float(m.step),
                      float(m.start_time), float(m.stop_time), m.fmu_kind, m.fmi_version),
        instances=tuple(_instance(name, i, m) for name, i in model.fmus.items()),
        connections=tuple((_split(a), _split(b)) for a, b in model.connections),
        signals=tuple(Signal(_split(t), tuple(spec.model_dump(exclude_unset=True).items()))
                      for t, spec in model.signals.items()),
        events=tuple(sorted((Event(float(e.time), tuple((_split(k), val) for k, val in e.set.items()))
                             for e in model.events), key=lambda e: e.time)),
        output=Output(out.interval, None if out.variables is None else tuple(map(_split, out.variables)),
                      tuple(map(_split, out.envelope))),
        metrics=None if met is None else Metrics(float(met.transient), _split(met.error), _split(met.command),
                                                 _split(met.surface), _split(met.boundary)),
        base_dir=base_dir,
        raw=raw,
        model=model,
    )


def to_dict(s: Scenario) -> dict:
    """The resolved scenario as plain data (defaults filled in, from the model), for scenario.resolved.yaml."""
    data = models.dump(s.model)
    data["name"] = s.name
    data["events"] = sorted(data["events"], key=lambda e: e["time"])
    return data


def feedback_delay(scenario, parameters) -> float:
    """D in steps: 1 for Jacobi (0 Gauss-Seidel) plus every instance's `dead_time` parameter / h.

    parameters: instance -> [(name, value)], as a system plan holds them."""
    tau = sum(float(value) for values in parameters.values() for name, value in values if name == "dead_time")
    return (1.0 if scenario.master.algorithm == "jacobi" else 0.0) + tau / scenario.master.step
