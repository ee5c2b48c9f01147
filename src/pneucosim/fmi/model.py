"""What the master needs from an FMU's modelDescription.xml: its variables, read once and cached.

model_info(path) reads with fmpy's parser (no binary is loaded) and refuses anything but an FMI 2.0 or
FMI 3.0 FMU with a co-simulation or a Model Exchange interface (or both); ModelInfo.variable(name, where) is
the one place unknown variable names get their one-line error with a close-match suggestion.

A ModelInfo describes the FMU and, once a plan has chosen it (hosted), how this run hosts it: `interface`
(co-simulation, or model-exchange: integrated by the master, fmi/exchange.py) and, for Model Exchange,
the solver settings (Solver).

Types are the master's: Real, Integer, Boolean (FMI 2.0's names). An FMI 3.0 Float64 is a Real, an
Int32 an Integer; every other FMI 3.0 type (Float32, Int8 ... UInt64, String, Binary, Clock) keeps
its FMI 3.0 name, which the master cannot set, connect or record (system.py says so per variable).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

from fmpy import read_model_description

from ..config.checks import suggest
from ..config.models import Solver as _SolverFormat
from ..errors import ScenarioError


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    description: str
    unit: str | None
    start: object
    minimum: float | None = None  # the modelDescription's min, if any


INTERFACES = ("co-simulation", "model-exchange")


@dataclass(frozen=True)
class Exchange:
    """The Model Exchange interface of an FMU, as its model description declares it."""

    model_identifier: str
    states: int             # numberOfContinuousStates
    event_indicators: int   # numberOfEventIndicators
    completed_step: bool    # whether it needs fmi2/fmi3CompletedIntegratorStep after every integrator step


_DEFAULTS = _SolverFormat()


@dataclass(frozen=True)
class Solver:
    """How the master integrates a Model Exchange unit between communication points (fmi/exchange.py):
    method cvode (fmpy's SUNDIALS CVODE, BDF, relative_tolerance; absolute tolerance = relative_tolerance
    times the states' nominals) or euler (forward Euler of fixed step max_step, else the communication
    step); max_step: the largest internal step (None: CVODE's own choice, bounded by the communication
    step and the FMU's events). The defaults are the scenario format's (config/models.py, Solver)."""

    method: str = _DEFAULTS.method
    relative_tolerance: float = _DEFAULTS.relative_tolerance
    max_step: float | None = _DEFAULTS.max_step


@dataclass(frozen=True)
class ModelInfo:
    """What the master needs from a modelDescription.xml."""

    path: Path
    model_name: str
    model_identifier: str
    guid: str
    variables: dict  # name -> Variable
    kind: str = "other"  # "native" (pneucosim's C FMUs), "pythonfmu" or "other", from generationTool
    fmi_version: str = "2.0"  # "2.0" or "3.0"
    interfaces: tuple = ("co-simulation",)  # what the FMU has, of INTERFACES
    exchange: Exchange | None = None  # its Model Exchange interface, if it has one
    interface: str = "co-simulation"  # how this run hosts it (hosted)
    solver: Solver | None = None  # for interface model-exchange: the master's integrator (hosted)

    def variable(self, name: str, where: str) -> Variable:
        if name not in self.variables:
            raise ScenarioError(f"{where}: '{name}' is not a variable of {self.model_name}"
                                f"{suggest(name, self.variables)}")
        return self.variables[name]


MASTER_TYPES = {"Float64": "Real", "Int32": "Integer"}  # FMI 3.0 -> the master's (FMI 2.0's) names


@lru_cache(maxsize=64)
def _model_info(path: str, stamp: tuple) -> ModelInfo:
    md = read_model_description(path)
    if md.fmiVersion not in ("2.0", "3.0") or (md.coSimulation is None and md.modelExchange is None):
        raise ScenarioError(f"{path}: not an FMI 2.0 or FMI 3.0 FMU for co-simulation or Model Exchange "
                            f"(fmiVersion {md.fmiVersion}, co-simulation: {md.coSimulation is not None}, "
                            f"Model Exchange: {md.modelExchange is not None})")
    variables = {sv.name: Variable(sv.name, sv.valueReference, MASTER_TYPES.get(sv.type, sv.type), sv.causality,
                                   sv.variability, sv.description or "",
                                   sv.unit or (sv.declaredType.unit if sv.declaredType else None),
                                   sv.start, None if sv.min is None else float(sv.min))
                 for sv in md.modelVariables}
    token = md.instantiationToken if md.fmiVersion == "3.0" else md.guid
    me = md.modelExchange
    exchange = None if me is None else Exchange(me.modelIdentifier, md.numberOfContinuousStates,
                                                md.numberOfEventIndicators, bool(me.needsCompletedIntegratorStep))
    interfaces = tuple(i for i, part in zip(INTERFACES, (md.coSimulation, me)) if part is not None)
    cs = md.coSimulation
    return ModelInfo(Path(path), md.modelName, (cs or me).modelIdentifier, token, variables,
                     kind_of(md.generationTool), md.fmiVersion, interfaces, exchange,
                     "co-simulation" if cs is not None else "model-exchange")


def hosted(info: ModelInfo, interface: str, solver: Solver | None = None) -> ModelInfo:
    """The FMU as model_info read it, hosted through `interface` (one of info.interfaces), with the
    solver for Model Exchange (default Solver()); its model_identifier becomes that interface's."""
    if interface == "co-simulation":
        return info
    return replace(info, interface=interface, solver=solver or Solver(),
                   model_identifier=info.exchange.model_identifier)


def kind_of(generation_tool: str | None) -> str:
    """Which kind of FMU a model description's generationTool names."""
    tool = generation_tool or ""
    if tool.startswith("pneucosim native"):
        return "native"
    return "pythonfmu" if tool.startswith("PythonFMU") else "other"


def model_info(path: Path) -> ModelInfo:
    """Read (and cache while the file is unchanged) an FMU's model description."""
    path = Path(path).resolve()
    try:
        stat = path.stat()
        return _model_info(str(path), (stat.st_size, stat.st_mtime_ns))
    except ScenarioError:
        raise
    except Exception as exc:  # fmpy raises plain exceptions for broken archives and XML
        raise ScenarioError(f"{path}: cannot read the model description: {exc}") from None
