"""The scenario format as pydantic v2 models: strict types, unknown keys forbidden.

These models are the one description of a scenario file: they validate it (config/scenario.py turns
the first error into a one-line ScenarioError, config/checks.py and errors.py), give the resolved scenario
(model_dump) and the JSON Schema that editors read (`pneucosim schema`, schemas/).

Checks that involve several sections (instance references, stop_time > start_time, ...) run in
ScenarioModel's after-validator and raise ScenarioError with the full key path.
"""
from __future__ import annotations

import math
from typing import Annotated, Any, Literal, Union

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, WithJsonSchema, create_model, model_validator

from ..errors import ScenarioError
from . import checks as v
from .signals import KINDS, parse_signal

ALGORITHMS = ("gauss-seidel", "jacobi")
FMU_KINDS = ("auto", "native", "python")
FMI_VERSIONS = ("auto", 2, 3)
INTERFACES = ("auto", "co-simulation", "model-exchange")
SOLVERS = ("cvode", "euler")
METRIC_SIGNALS = {"error": "controller.e", "command": "controller.u", "surface": "controller.S",
                  "boundary": "controller.delta"}
FILE_NAME = r"^[^./\\\x00-\x1f\x7f][^/\\\x00-\x1f\x7f]*$"
VARREF = r"^[^.]+\..+$"


class Strict(BaseModel):
    """Strict types, no NaN or infinity, unknown keys refused with a close-match suggestion."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data):
        if isinstance(data, dict):
            allowed = [f.alias or name for name, f in cls.model_fields.items()]
            for key in data:
                if key not in allowed:
                    raise v.UnknownKeyLike(key, f"unknown key{v.suggest(key, allowed)}; allowed: {', '.join(allowed)}")
        return data


def _file_name(value: str) -> str:
    problem = v.file_name_problem(value)
    if problem:
        raise ValueError(problem)
    return value


def _varref(value: str) -> str:
    instance, dot, variable = value.partition(".")
    if not dot or not instance or not variable:
        raise ValueError(f"'{value}' is not of the form instance.variable")
    return value


def _pair(value):
    if not isinstance(value, list) or len(value) != 2:
        raise ValueError(f"expected [source.output, target.input], got {value!r}")
    return value


def _no_false(value):
    return None if value is False else value


FileName = Annotated[str, AfterValidator(_file_name), Field(json_schema_extra={"pattern": FILE_NAME})]
VarRef = Annotated[str, AfterValidator(_varref), Field(description="instance.variable", json_schema_extra={"pattern": VARREF})]
Number = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0)]
Value = Union[bool, int, float, str]
Connection = Annotated[list[VarRef], BeforeValidator(_pair), Field(min_length=2, max_length=2)]


class Master(Strict):
    """The co-simulation master: coupling, step h and horizon."""

    algorithm: Literal[ALGORITHMS] = "gauss-seidel"
    order: list[str] | None = Field(None, description="instances in stepping order (default: discrete outputs first)")
    step: Positive = Field(description="communication step h in s")
    start_time: Number = 0.0
    stop_time: Number
    fmu_kind: Literal[FMU_KINDS] = Field("auto", description="the built-in models' FMUs: native (C), python "
                                         "(pythonfmu) or auto (a current build in the FMU folder, else native "
                                         "where a C compiler exists)")
    fmi_version: Literal[FMI_VERSIONS] = Field("auto", description="the built-in models' FMI version: 2, 3 (native "
                                               "only) or auto (a current build in the FMU folder, else 2)")


class Solver(Strict):
    """The master's integrator for a Model Exchange unit (fmi/exchange.py)."""

    method: Literal[SOLVERS] = Field("cvode", description="cvode (SUNDIALS CVODE through fmpy, BDF) or euler "
                                     "(forward Euler of fixed step max_step)")
    relative_tolerance: Positive = Field(1e-6, description="CVODE's relative tolerance (absolute: this times "
                                         "the states' nominals)")
    max_step: Positive | None = Field(None, description="largest internal step in s (euler: its step; default "
                                      "the communication step)")


class Instance(Strict):
    """One FMU instance: a built-in model name or an .fmu path, and its start values."""

    fmu: str = Field(description="SlidingModeController, PneumaticCylinder, SignalSource or a path to an .fmu")
    parameters: dict[str, Value] = Field(default_factory=dict)
    kind: Literal[FMU_KINDS] | None = Field(None, description="this instance's FMU kind (default: master.fmu_kind)")
    fmi_version: Literal[FMI_VERSIONS] | None = Field(None, description="this instance's FMI version "
                                                      "(default: master.fmi_version)")
    interface: Literal[INTERFACES] = Field("auto", description="how the master runs the FMU: co-simulation, "
                                           "model-exchange (the master integrates it) or auto (co-simulation "
                                           "when the FMU has it)")
    solver: Solver | None = Field(None, description="the integrator of a model-exchange unit (default: cvode, "
                                  "relative_tolerance 1e-6)")

    @model_validator(mode="before")
    @classmethod
    def _null_parameters(cls, data):
        if isinstance(data, dict) and data.get("parameters", ...) is None:
            return {**data, "parameters": {}}
        return data


def _signal_model(kind: str, params: dict) -> type:
    fields = {"type": (Literal[kind], ...)}
    for key, default in params.items():
        if key == "points":
            fields[key] = (list[Annotated[list[Number], Field(min_length=2, max_length=2)]], ...)
        elif key == "interpolation":
            fields[key] = (Literal["hold", "linear"], default)
        else:
            fields[key] = (Number | None, default) if default is None and kind == "sine" else \
                (Number, ... if default is None else default)
    return create_model(f"{kind.capitalize()}Signal", __base__=Strict, **fields)


SIGNAL_MODELS = {kind: _signal_model(kind, params) for kind, params in KINDS.items()}
SignalSpec = Annotated[Union[tuple(SIGNAL_MODELS.values())], Field(discriminator="type")]


class Event(Strict):
    """At the first communication point at or after `time`, set the variables."""

    time: Number
    set: dict[VarRef, Union[int, float, str]] = Field(min_length=1)


class Output(Strict):
    """What trace.csv records, and how often."""

    interval: Positive | None = None
    variables: list[VarRef] | None = None
    envelope: list[VarRef] = Field(default_factory=list)


class Metrics(Strict):
    """The metrics window and the variables they read."""

    transient: Annotated[float, Field(ge=0)] = 0.0
    error: VarRef = METRIC_SIGNALS["error"]
    command: VarRef = METRIC_SIGNALS["command"]
    surface: VarRef = METRIC_SIGNALS["surface"]
    boundary: VarRef = METRIC_SIGNALS["boundary"]


class ScenarioModel(Strict):
    """A pneucosim scenario file (docs/scenarios.md)."""

    model_config = ConfigDict(title="pneucosim scenario")

    name: FileName | None = Field(None, description="results folder name (default: the file's stem)")
    description: str = ""
    master: Master
    fmus: dict[Annotated[str, Field(json_schema_extra={"pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"})], Instance] = Field(min_length=1)
    connections: list[Connection] = Field(default_factory=list)
    signals: dict[VarRef, SignalSpec] = Field(default_factory=dict)
    events: list[Event] = Field(default_factory=list)
    output: Output = Field(default_factory=Output)
    metrics: Annotated[Metrics | None, BeforeValidator(_no_false)] = Field(default_factory=Metrics)

    @model_validator(mode="before")
    @classmethod
    def _nulls(cls, data):
        """An empty section (`signals:` with nothing after it) means its default."""
        if isinstance(data, dict):
            data = {k: val for k, val in data.items()
                    if not (val is None and k in ("connections", "signals", "events", "output", "description"))}
        return data

    @model_validator(mode="after")
    def _consistent(self):
        names = list(self.fmus)
        for name in names:
            if not name.isidentifier():
                raise ScenarioError(f"fmus.{name}: instance names must be identifiers (letters, digits, _)")
        m = self.master
        if not m.stop_time > m.start_time:
            raise ScenarioError(f"master.stop_time: must be > start_time ({m.start_time:g}), got {m.stop_time:g}")
        if m.order is not None:
            for i, x in enumerate(m.order):
                v.string(x, f"master.order[{i}]", names)
            if sorted(m.order) != sorted(names):
                raise ScenarioError(f"master.order: must list every instance exactly once "
                                    f"({', '.join(names)}), got [{', '.join(m.order)}]")
        for i, (a, b) in enumerate(self.connections):
            _ref(a, f"connections[{i}][0]", names)
            _ref(b, f"connections[{i}][1]", names)
        for target, spec in self.signals.items():
            _ref(target, f"signals.{target}", names)
            parse_signal(spec.model_dump(exclude_unset=True), f"signals.{target}")
        for i, e in enumerate(self.events):
            for key in e.set:
                _ref(key, f"events[{i}].set.{key}", names)
        out = self.output
        if out.interval is not None and out.interval < m.step * (1 - 1e-9):
            raise ScenarioError(f"output.interval: must be >= master.step ({m.step:g}), got {out.interval:g}")
        for key in ("variables", "envelope"):
            for i, x in enumerate(getattr(out, key) or ()):
                _ref(x, f"output.{key}[{i}]", names)
        if self.metrics is not None and m.start_time + self.metrics.transient >= m.stop_time:
            raise ScenarioError(f"metrics.transient: must end before stop_time "
                                f"({m.stop_time - m.start_time:g} s after start), got {self.metrics.transient:g}")
        if not math.isfinite(m.stop_time - m.start_time):
            raise ScenarioError(f"master.stop_time: the horizon stop_time - start_time overflows, got {m.stop_time:g}")
        return self


def _ref(value: str, path: str, names) -> tuple[str, str]:
    instance, variable = value.split(".", 1)
    if instance not in names:
        raise ScenarioError(f"{path}: unknown instance '{instance}'{v.suggest(instance, names)}; "
                            f"instances: {', '.join(names)}")
    return instance, variable


def dump(model: ScenarioModel) -> dict[str, Any]:
    """The resolved scenario as plain data: every default filled in."""
    data = model.model_dump(mode="python")
    data["signals"] = {t: spec.model_dump(exclude_unset=True) for t, spec in model.signals.items()}
    return data


_AXIS_SCHEMA = {"description": "a list of values, {logspace: [lo_exp, hi_exp, n]} or {linspace: [lo, hi, n]}",
                "anyOf": [{"type": "array", "minItems": 1},
                          *({"type": "object", "additionalProperties": False, "required": [k],
                             "properties": {k: {"type": "array", "minItems": 3, "maxItems": 3,
                                                "prefixItems": [{"type": "number"}, {"type": "number"},
                                                                {"type": "integer", "minimum": 1}]}}}
                            for k in ("logspace", "linspace"))]}


class Heatmap(Strict):
    """The grid keys on the heatmap's axes."""

    x: str
    y: str


class SweepModel(Strict):
    """A pneucosim sweep file (docs/sweeps.md); the grid's forms are checked by sweeps/spec.py."""

    model_config = ConfigDict(title="pneucosim sweep")

    base: str = Field(description="the base scenario, relative to this file")
    name: FileName | None = Field(None, description="results folder name (default: the file's stem)")
    description: str = ""
    set: dict[str, Any] | None = Field(None, description="dotted overrides of the base, as with --set")
    grid: dict[str, Annotated[Any, WithJsonSchema(_AXIS_SCHEMA)]] = Field(
        description="dotted key: its values; the points are the product of the axes, the last fastest")
    metric: str = Field("max_abs_error_after_transient", description="the heatmap's colour")
    heatmap: Heatmap | None = None
