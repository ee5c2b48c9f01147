"""Parameter sweeps: the sweep file, its grid and the validation of every point.

A sweep file is YAML (docs/sweeps.md):

    base: quickstart.yaml                        # the base scenario, relative to this file (required)
    set: {master.stop_time: 3}                   # dotted overrides of the base, as with --set
    grid:                                        # the points: the product of the axes in file order,
      master.step: {logspace: [-5, -2, 13]}      #   the last key fastest; logspace: 10^lo..10^hi,
      controller.delta: {linspace: [1, 50, 5]}   #   linspace: lo..hi, n values; or a list of values
    metric: max_abs_error_after_transient        # the heatmap's colour (default); name, description
    heatmap: {x: master.step, y: controller.delta}   # default when both are grid keys; null: none

Every point's scenario is parsed before anything runs, and checked against the FMUs (system.plan) for
the first point and the first point holding each value of each axis; errors name the key path
(`grid.<key> = <value>: ...`). Running a checked sweep is sweep_run.py.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pydantic import ValidationError

from ..config import checks as v
from ..config import models, scenario
from ..config.yamlio import load
from ..cosim.metrics import OnlineMetrics
from ..errors import ScenarioError
from ..builtin import build as fmus
from ..cosim import system
from .store import canonical

SPACINGS = ("logspace", "linspace")
DEFAULT_METRIC = "max_abs_error_after_transient"
DEFAULT_HEATMAP = ("master.step", "controller.delta")
METRICS = (*OnlineMetrics(0.0).result(), "steps", "wall_time_s")
SIGNIFICANT = 12  # spaced grid values are rounded to 12 digits: stable point keys, readable tables
MAX_POINTS = 100_000  # a grid larger than this is a typo, not a plan (and would not fit in memory)
GRID_FORMS = "a list of values, {logspace: [lo_exp, hi_exp, n]} or {linspace: [lo, hi, n]}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file (the points are not yet checked: see check())."""

    path: Path
    name: str
    description: str
    base_dir: Path    # the base scenario's folder: relative fmu paths resolve against it
    base: dict        # the base scenario after `set`
    axes: tuple       # ((key, (value, ...)), ...) in file order
    metric: str
    heatmap: tuple[str, str] | None

    @property
    def keys(self) -> list[str]:
        return [key for key, _ in self.axes]

    def points(self) -> list[dict]:
        """The grid points in product order (the last axis varies fastest)."""
        return [dict(zip(self.keys, combo)) for combo in itertools.product(*(vals for _, vals in self.axes))]

    def scenario_raw(self, point: dict) -> dict:
        """The base scenario with the point's values set."""
        raw = self.base
        for key, value in point.items():
            raw = scenario.set_path(raw, key, value)
        return raw

    def definition(self) -> dict:
        """What --resume compares: the base after `set` (without name and description), the grid, and
        the models: the source hash of each built-in FMU, the file hash of each FMU given by path, so
        that results of a changed model are never mixed with older ones."""
        base = {k: val for k, val in self.base.items() if k not in ("name", "description")}
        return {"base": base, "grid": [[key, list(values)] for key, values in self.axes],
                "models": self.model_hashes()}

    def model_hashes(self) -> dict:
        """{fmu entry: hash} for the base scenario's FMUs (a grid over `fmus.*.fmu` is hashed at run)."""
        out = {}
        for spec in (self.base.get("fmus") or {}).values():
            ref = spec.get("fmu") if isinstance(spec, dict) else None
            if not isinstance(ref, str):
                continue
            if ref in fmus.BUILTIN:
                out[ref] = fmus.source_hash(fmus.BUILTIN[ref])
            elif (self.base_dir / ref).is_file():
                out[ref] = fmus.file_hash(self.base_dir / ref)
        return out


@dataclass(frozen=True)
class Point:
    idx: int
    point: dict
    raw: dict
    cost: float       # communication steps, to start the longest runs first


def read(path: Path) -> Sweep:
    """Load and validate a sweep file; errors are ScenarioErrors starting with the file name."""
    path = Path(path)
    raw = load(path)
    try:
        return parse(raw, path)
    except ScenarioError as exc:
        text = str(exc)
        raise ScenarioError(text if text.startswith(str(path)) else f"{path}: {text}") from None


def parse(raw, path: Path) -> Sweep:
    """Validate a sweep mapping (config.models.SweepModel) read from `path` (the base is read relative to it)."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"sweep: expected a mapping at the top level, got {v.type_name(raw)}")
    try:
        model = models.SweepModel.model_validate(raw)
    except ValidationError as exc:
        raise v.from_validation_error(exc, "sweep") from None
    name = model.name if model.name is not None else v.file_name(Path(path).stem, "name")
    base_path = Path(path).parent / model.base
    base = load(base_path)
    if not isinstance(base, dict):
        raise ScenarioError(f"base: {base_path} does not hold a scenario mapping")
    changes = model.set or {}
    for key, value in changes.items():
        base = _set(base, key, value, f"set.{key}")
    if not model.grid:
        raise ScenarioError("grid: give at least one key with its values, e.g. controller.delta: [5, 25]")
    for key in model.grid:
        if key in changes:
            raise ScenarioError(f"grid.{key}: is also in set; give it in one place")
    axes = tuple((key, axis_values(spec, f"grid.{key}")) for key, spec in model.grid.items())
    total = math.prod(len(values) for _, values in axes)
    if total > MAX_POINTS:
        raise ScenarioError(f"grid: {total} points; at most {MAX_POINTS} in one sweep")
    metric = v.string(model.metric, "metric", METRICS)
    try:
        heatmap = _heatmap(model, axes)
    except ScenarioError:
        _grid_keys_first(Sweep(Path(path), name, model.description, base_path.parent, base, axes, metric, None), model)
        raise
    return Sweep(Path(path), name, model.description, base_path.parent, base, axes, metric, heatmap)


def _grid_keys_first(sweep: Sweep, model) -> None:
    """Before a heatmap axis that names a key close to a grid key ('controller.delta' beside the grid's
    'controller.deltaa'), the grid key is checked against the FMUs: a typo there is reported as its
    own, so that the user does not copy it into the heatmap."""
    heatmap = model.heatmap
    names = [getattr(heatmap, axis, None) for axis in ("x", "y")] if heatmap is not None else []
    if not any(n not in sweep.keys and v.suggest(n, sweep.keys) for n in names if isinstance(n, str)):
        return
    point = sweep.points()[0]
    _checked(sweep, point, sweep.scenario_raw(point),
             lambda raw: system.plan(scenario.parse(raw, default_name=sweep.name, base_dir=sweep.base_dir)))


TIME_KEYS = ("master.step", "master.start_time", "master.stop_time", "output.interval", "metrics.transient")


def key_units(sweep: Sweep, fmu_dir: Path | None = None) -> dict:
    """Each grid key and the metric -> its unit: seconds for the times, an FMU variable's unit as its
    model description declares it ('1': none), None for a key without one (master.algorithm)."""
    from ..cosim.results import NO_UNIT, metric_units, units_of
    plan = system.plan(scenario.parse(sweep.scenario_raw(sweep.points()[0]), default_name=sweep.name,
                                      base_dir=sweep.base_dir), fmu_dir)
    variables = units_of(plan)
    out = {sweep.metric: metric_units(plan).get(sweep.metric)}
    for key in sweep.keys:
        parts = key.split(".")
        if key in TIME_KEYS:
            out[key] = "s"
        elif len(parts) == 4 and parts[0] == "fmus" and parts[2] == "parameters":
            out[key] = variables.get(f"{parts[1]}.{parts[3]}", NO_UNIT)
        else:
            out[key] = variables.get(key)
    return out


def is_sweep_file(path) -> bool:
    """Whether path holds a sweep file's mapping (base and grid) rather than a scenario."""
    try:
        raw = load(Path(path))
    except ScenarioError:
        return False
    return isinstance(raw, dict) and {"base", "grid"} <= set(raw)


def _set(raw, key, value, where):
    if not isinstance(key, str):
        raise ScenarioError(f"{where}: keys are dotted paths such as master.step")
    try:
        return scenario.set_path(raw, key, value)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {str(exc).removeprefix(f'--set {key}: ')}") from None


def axis_values(spec, where: str) -> tuple:
    """The values of one grid axis: a list as given, or numbers spaced by numpy."""
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in SPACINGS:
            raise ScenarioError(f"{where}: expected {GRID_FORMS}, got {spec!r}")
        kind, args = next(iter(spec.items()))
        values = _spaced(kind, args, f"{where}.{kind}")
    elif isinstance(spec, list):
        values = spec
        if not values:
            raise ScenarioError(f"{where}: an empty list gives no points")
    else:
        raise ScenarioError(f"{where}: expected {GRID_FORMS}, got {v.type_name(spec)}")
    seen = set()
    for value in values:
        if canonical(value) in seen:
            raise ScenarioError(f"{where}: the value {value!r} appears more than once")
        seen.add(canonical(value))
    return tuple(values)


def _spaced(kind, args, where) -> list:
    ends = "lo_exp, hi_exp" if kind == "logspace" else "lo, hi"
    if not isinstance(args, list) or len(args) != 3:
        raise ScenarioError(f"{where}: expected [{ends}, n], got {args!r}")
    lo, hi = v.number(args[0], f"{where}[0]"), v.number(args[1], f"{where}[1]")
    n = args[2]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"{where}[2]: n must be an integer >= 1, got {n!r}")
    if n > MAX_POINTS:
        raise ScenarioError(f"{where}[2]: at most {MAX_POINTS} values, got {n}")
    with np.errstate(over="ignore"):
        values = (np.logspace if kind == "logspace" else np.linspace)(lo, hi, n)
    if not np.all(np.isfinite(values)):
        raise ScenarioError(f"{where}: the values overflow, got {args!r}")
    return [float(f"{x:.{SIGNIFICANT}g}") for x in values]


def _heatmap(model, axes):
    keys, values = [k for k, _ in axes], dict(axes)
    if "heatmap" not in model.model_fields_set:
        return DEFAULT_HEATMAP if all(k in keys for k in DEFAULT_HEATMAP) else None
    if model.heatmap is None:
        return None
    x, y = (v.string(getattr(model.heatmap, axis), f"heatmap.{axis}", keys) for axis in ("x", "y"))
    if x == y:
        raise ScenarioError(f"heatmap.y: must differ from heatmap.x ({x})")
    for axis, key in (("x", x), ("y", y)):
        if any(isinstance(val, bool) or not isinstance(val, (int, float)) for val in values[key]):
            raise ScenarioError(f"heatmap.{axis}: grid.{key} must hold numbers only to be an axis")
    return x, y


def check(sweep: Sweep, fmu_dir: Path | None = None) -> list[Point]:
    """Parse every point's scenario, plan the first point and one point per axis value; -> Points."""
    def parsed(raw):
        return scenario.parse(raw, default_name=sweep.name, base_dir=sweep.base_dir)

    def planned(raw):
        return system.plan(parsed(raw), fmu_dir)

    out = []
    for idx, point in enumerate(sweep.points()):
        raw = sweep.scenario_raw(point)
        m = _checked(sweep, point, raw, parsed).master
        out.append(Point(idx, point, raw, math.ceil((m.stop_time - m.start_time) / m.step)))
    strides = [math.prod(len(vals) for _, vals in sweep.axes[i + 1:]) for i in range(len(sweep.axes))]
    firsts = sorted({0} | {j * stride for stride, (_, vals) in zip(strides, sweep.axes) for j in range(len(vals))})
    for idx in firsts:
        _checked(sweep, out[idx].point, out[idx].raw, planned)
    return out


def _checked(sweep, point, raw, check):
    """check(raw); a ScenarioError is re-raised naming the grid key found responsible, if any."""
    try:
        return check(raw)
    except ScenarioError as exc:
        error = exc
    for key in point:  # the key whose removal makes the point valid
        try:
            check(sweep.scenario_raw({k: val for k, val in point.items() if k != key}))
        except ScenarioError:
            continue
        raise ScenarioError(f"grid.{key} = {point[key]!r}: {error}") from None
    shown = ", ".join(f"{k}={val!r}" for k, val in point.items())
    raise ScenarioError(f"grid point {shown}: {error}") from None
