"""Scenario files: YAML -> validated, frozen dataclasses (dotted overrides, --set, are overrides.py).

Structure only is checked here (keys, types, ranges). Names of variables are checked against the
FMUs' model descriptions when the system is assembled (system.py), with the same one-line messages.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from . import checks as v
from .overrides import SECTIONS, apply_override, parse_override, set_path  # noqa: F401 (API)
from .signals import SIGNAL_KEYS, make_signal
from .yamlio import load

ALGORITHMS = ("gauss-seidel", "jacobi")
MASTER_KEYS = ("algorithm", "order", "step", "start_time", "stop_time")
METRIC_SIGNALS = {"error": "controller.e", "command": "controller.u", "surface": "controller.S",
                  "boundary": "controller.delta"}


@dataclass(frozen=True)
class Master:
    algorithm: str = "gauss-seidel"
    order: tuple[str, ...] | None = None  # None: discrete-output instances first, then fmus order
    step: float = 1.0e-3
    start_time: float = 0.0
    stop_time: float = 1.0


@dataclass(frozen=True)
class Instance:
    name: str
    fmu: str
    parameters: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Signal:
    target: tuple[str, str]
    spec: tuple[tuple[str, Any], ...]

    def function(self):
        return make_signal(dict(self.spec), "signals")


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
    """Validate a scenario mapping into a Scenario."""
    raw = v.mapping(raw, "scenario", SECTIONS, required=("master", "fmus"))
    instances = _instances(raw["fmus"])
    names = [i.name for i in instances]
    master = _master(raw["master"], names)
    return Scenario(
        name=v.string(raw.get("name", default_name), "name"),
        description=v.string(raw.get("description", ""), "description"),
        master=master,
        instances=instances,
        connections=_connections(raw.get("connections") or [], names),
        signals=_signals(raw.get("signals") or {}, names),
        events=_events(raw.get("events") or [], names),
        output=_output(raw.get("output") or {}, names, master.step),
        metrics=_metrics(raw.get("metrics", {}), master),
        base_dir=Path(base_dir),
        raw=raw,
    )


def _instance_ref(value, path, names):
    instance, variable = v.varref(value, path)
    if instance not in names:
        raise ScenarioError(f"{path}: unknown instance '{instance}'{v.suggest(instance, names)}; "
                            f"instances: {', '.join(names)}")
    return instance, variable


def _master(raw, names) -> Master:
    raw = v.mapping(raw, "master", MASTER_KEYS, required=("step", "stop_time"))
    algorithm = v.string(raw.get("algorithm", "gauss-seidel"), "master.algorithm", ALGORITHMS)
    start = v.number(raw.get("start_time", 0.0), "master.start_time")
    stop = v.number(raw["stop_time"], "master.stop_time")
    if not stop > start:
        raise ScenarioError(f"master.stop_time: must be > start_time ({start:g}), got {stop:g}")
    order = None
    if "order" in raw:
        order = tuple(v.string(x, f"master.order[{i}]", names)
                      for i, x in enumerate(v.sequence(raw["order"], "master.order")))
        if sorted(order) != sorted(names):
            raise ScenarioError(f"master.order: must list every instance exactly once "
                                f"({', '.join(names)}), got [{', '.join(order)}]")
    return Master(algorithm, order, v.number(raw["step"], "master.step", positive=True), start, stop)


def _instances(raw) -> tuple[Instance, ...]:
    raw = v.mapping(raw, "fmus", list(raw) if isinstance(raw, dict) else ())
    if not raw:
        raise ScenarioError("fmus: at least one FMU instance is required")
    out = []
    for name, spec in raw.items():
        path = f"fmus.{name}"
        if not isinstance(name, str) or not name.isidentifier():
            raise ScenarioError(f"{path}: instance names must be identifiers (letters, digits, _)")
        spec = v.mapping(spec, path, ("fmu", "parameters"), required=("fmu",))
        params = v.mapping(spec.get("parameters") or {}, f"{path}.parameters",
                           list(spec.get("parameters") or {}))
        for key, value in params.items():
            if not isinstance(value, (int, float, str, bool)):
                raise ScenarioError(f"{path}.parameters.{key}: expected a number, boolean or name, "
                                    f"got {v.type_name(value)}")
        out.append(Instance(name, v.string(spec["fmu"], f"{path}.fmu"), tuple(params.items())))
    return tuple(out)


def _connections(raw, names):
    out = []
    for i, item in enumerate(v.sequence(raw, "connections")):
        path = f"connections[{i}]"
        if not isinstance(item, list) or len(item) != 2:
            raise ScenarioError(f"{path}: expected [source.output, target.input], got {item!r}")
        out.append((_instance_ref(item[0], path + "[0]", names), _instance_ref(item[1], path + "[1]", names)))
    return tuple(out)


def _signals(raw, names):
    raw = v.mapping(raw, "signals", list(raw) if isinstance(raw, dict) else ())
    out = []
    for target, spec in raw.items():
        ref = _instance_ref(target, f"signals.{target}", names)
        spec = v.mapping(spec, f"signals.{target}", SIGNAL_KEYS, required=("type",))
        make_signal(spec, f"signals.{target}")  # validates the parameters
        out.append(Signal(ref, tuple(spec.items())))
    return tuple(out)


def _events(raw, names):
    out = []
    for i, item in enumerate(v.sequence(raw, "events")):
        path = f"events[{i}]"
        item = v.mapping(item, path, ("time", "set"), required=("time", "set"))
        changes = v.mapping(item["set"], f"{path}.set", list(item["set"]) if isinstance(item["set"], dict) else ())
        if not changes:
            raise ScenarioError(f"{path}.set: give at least one instance.variable: value")
        sets = []
        for key, value in changes.items():
            if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                raise ScenarioError(f"{path}.set.{key}: expected a number or name, got {v.type_name(value)}")
            sets.append((_instance_ref(key, f"{path}.set.{key}", names), value))
        out.append(Event(v.number(item["time"], f"{path}.time"), tuple(sets)))
    return tuple(sorted(out, key=lambda e: e.time))


def _output(raw, names, step) -> Output:
    raw = v.mapping(raw, "output", ("interval", "variables", "envelope"))
    interval = raw.get("interval")
    if interval is not None:
        interval = v.number(interval, "output.interval", positive=True)
        if interval < step * (1 - 1e-9):
            raise ScenarioError(f"output.interval: must be >= master.step ({step:g}), got {interval:g}")
    variables = raw.get("variables")
    if variables is not None:
        variables = tuple(_instance_ref(x, f"output.variables[{i}]", names)
                          for i, x in enumerate(v.sequence(variables, "output.variables")))
    envelope = tuple(_instance_ref(x, f"output.envelope[{i}]", names)
                     for i, x in enumerate(v.sequence(raw.get("envelope") or [], "output.envelope")))
    return Output(interval, variables, envelope)


def _metrics(raw, master: Master) -> Metrics | None:
    if raw is None or raw is False:
        return None
    raw = v.mapping(raw, "metrics", ("transient", *METRIC_SIGNALS))
    transient = v.number(raw.get("transient", 0.0), "metrics.transient", nonnegative=True)
    if master.start_time + transient >= master.stop_time:
        raise ScenarioError(f"metrics.transient: must end before stop_time "
                            f"({master.stop_time - master.start_time:g} s after start), got {transient:g}")
    refs = {k: v.varref(raw.get(k, default), f"metrics.{k}") for k, default in METRIC_SIGNALS.items()}
    return Metrics(transient, **refs)


def to_dict(s: Scenario) -> dict:
    """The resolved scenario as plain data (defaults filled in), for scenario.resolved.yaml."""
    ref = ".".join
    m = s.master
    return {
        "name": s.name, "description": s.description,
        "master": {"algorithm": m.algorithm, **({"order": list(m.order)} if m.order else {}),
                   "step": m.step, "start_time": m.start_time, "stop_time": m.stop_time},
        "fmus": {i.name: {"fmu": i.fmu, "parameters": dict(i.parameters)} for i in s.instances},
        "connections": [[ref(a), ref(b)] for a, b in s.connections],
        "signals": {ref(sig.target): dict(sig.spec) for sig in s.signals},
        "events": [{"time": e.time, "set": {ref(k): val for k, val in e.set}} for e in s.events],
        "output": {"interval": s.output.interval,
                   "variables": None if s.output.variables is None else [ref(x) for x in s.output.variables],
                   "envelope": [ref(x) for x in s.output.envelope]},
        "metrics": None if s.metrics is None else {
            "transient": s.metrics.transient, **{k: ref(getattr(s.metrics, k)) for k in METRIC_SIGNALS}},
    }
