"""The system: FMU instances and their connections, checked against the model descriptions.

plan(scenario) resolves every `fmu:` entry, reads the model descriptions and checks every variable
the scenario names (close matches suggested), without instantiating anything: it is what
`pneucosim validate` runs. System(plan).started() instantiates, initialises and always frees.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..config.scenario import Scenario, feedback_delay
from ..errors import ScenarioError
from ..builtin import build as fmus, kinds
from ..fmi.instance import FMI2Instance
from ..fmi.instance3 import FMI3Instance
from ..fmi.exchange import FMI2Exchange, FMI3Exchange
from ..fmi.model import ModelInfo, Solver, hosted, model_info
from ..fmi.protocol import FMIInstance

Ref = tuple[str, str]  # (instance, variable)

TYPES = {"Real": (int, float), "Integer": (int,), "Boolean": (bool,)}
RECORDABLE = ("Real", "Integer", "Enumeration", "Boolean")  # the trace's types; connections are Real only


@dataclass(frozen=True)
class Plan:
    scenario: Scenario
    infos: dict[str, ModelInfo]                   # instance name -> its model description
    parameters: dict[str, list[tuple[str, object]]]  # instance -> [(variable, value of its type)]
    order: tuple[str, ...]                        # Gauss-Seidel order
    recorded: tuple[Ref, ...]                     # written to the trace
    filled: dict = None                           # instance -> {parameter: value} the plan filled in

    def info(self, ref) -> ModelInfo:
        return self.infos[ref[0]]


def checked_value(info: ModelInfo, name: str, value, where: str):
    """Check a value against the variable's type; names (law: sat) map through fmus.ALIASES."""
    var = info.variable(name, where)
    if var.type not in TYPES:
        raise ScenarioError(f"{where}: {name} is {var.type}; pneucosim sets Real (Float64), Integer (Int32) "
                            f"and Boolean variables")
    aliases = fmus.ALIASES.get(info.model_name, {}).get(name, {})
    if isinstance(value, str) and var.type in ("Integer", "Real"):
        if value not in aliases:
            allowed = f"one of: {', '.join(aliases)}" if aliases else f"a {var.type} number"
            raise ScenarioError(f"{where}: '{value}' is not allowed for {name}; expected {allowed}")
        return aliases[value]
    if isinstance(value, bool) != (var.type == "Boolean") or not isinstance(value, TYPES[var.type]):
        raise ScenarioError(f"{where}: {name} is {var.type}, got {type(value).__name__} {value!r}")
    if var.type == "Integer" and not -2**31 <= value < 2**31:
        raise ScenarioError(f"{where}: {name} is a 32-bit Integer, got {value}")
    if var.type == "Real" and not (abs(value) <= 1.7976931348623157e308 and value == value):
        raise ScenarioError(f"{where}: {name} must be a finite Real number, got {str(value)[:20]}")
    if var.minimum is not None and value < var.minimum:
        raise ScenarioError(f"{where}: {name} must be >= {var.minimum:g}, got {value:g}")
    return float(value) if var.type == "Real" else value


def _settable(info, name, where, *, tunable):
    var = info.variable(name, where)
    if var.causality == "parameter" and (var.variability == "tunable" or not tunable):
        return var
    if var.causality == "input":
        return var
    what = "a fixed parameter (it can only be set before the run)" if var.causality == "parameter" \
        else f"{var.causality}"
    raise ScenarioError(f"{where}: {name} is {what}; only "
                        f"{'tunable parameters and inputs' if tunable else 'parameters and inputs'} can be set")


def plan(scenario: Scenario, fmu_dir: Path | None = None) -> Plan:
    """Resolve and check a scenario against its FMUs. Raises ScenarioError naming the key path."""
    infos = {i.name: _hosted(i, model_info(kinds.resolve(i.fmu, scenario.base_dir, fmu_dir, i.kind, i.fmi_version)))
             for i in scenario.instances}
    parameters = {i.name: [(n, checked_value(infos[i.name], n, val, f"fmus.{i.name}.parameters.{n}"))
                           for n, val in i.parameters if _settable(infos[i.name], n,
                                                                   f"fmus.{i.name}.parameters.{n}", tunable=False)]
                  for i in scenario.instances}
    driven = _check_connections(scenario, infos)
    _check_signals(scenario, infos, driven)
    _check_events(scenario, infos, driven)
    recorded = _recorded(scenario, infos)
    _check_metrics(scenario, infos)
    filled = _fill_loop_delay(scenario, infos, parameters)
    return Plan(scenario, infos, parameters, _order(scenario, infos), recorded, filled)


def _hosted(inst, info: ModelInfo) -> ModelInfo:
    """The instance's FMU through the interface the scenario asks for (auto: co-simulation when the FMU
    has it, else Model Exchange), with its solver settings."""
    wanted = inst.interface
    if wanted == "auto":
        wanted = "co-simulation" if "co-simulation" in info.interfaces else "model-exchange"
    if wanted not in info.interfaces:
        raise ScenarioError(f"fmus.{inst.name}.interface: {info.model_name} ({info.path.name}) has no {wanted} "
                            f"interface; it has: {', '.join(info.interfaces)}")
    if inst.solver is not None and wanted != "model-exchange":
        raise ScenarioError(f"fmus.{inst.name}.solver: only for interface model-exchange ({inst.name} runs as "
                            f"co-simulation)")
    return hosted(info, wanted, None if inst.solver is None else Solver(**dict(inst.solver)))


MODEL_LAWS = ("implicit", "equivalent", 2, 3)  # the laws that predict over loop_delay


def _fill_loop_delay(scenario, infos, parameters) -> dict:
    """A controller with a sampling-aware law (at the start or by an event) whose loop_delay the scenario
    leaves out gets D = coupling + dead time/h (feedback_delay); returns what was filled in."""
    filled = {}
    for inst in scenario.instances:
        if infos[inst.name].model_name != "SlidingModeController":
            continue
        given = dict(inst.parameters)
        laws = [given.get("law")] + [v for e in scenario.events for (i, n), v in e.set if (i, n) == (inst.name, "law")]
        if "loop_delay" in given or not any(law in MODEL_LAWS for law in laws if not isinstance(law, bool)):
            continue
        D = feedback_delay(scenario, parameters)  # the metrics' burst window uses the same D
        parameters[inst.name].append(("loop_delay", D))
        filled[inst.name] = {"loop_delay": D}
    return filled


def _check_connections(scenario, infos) -> dict:
    """Each connection goes from a Real output to a Real input driven once; returns input -> where."""
    driven = {}
    for k, (src, dst) in enumerate(scenario.connections):
        where = f"connections[{k}]"
        if infos[src[0]].variable(src[1], where + "[0]").causality != "output":
            raise ScenarioError(f"{where}[0]: {'.'.join(src)} is not an output; a connection goes from an output")
        target = infos[dst[0]].variable(dst[1], where + "[1]")
        if target.causality != "input":
            raise ScenarioError(f"{where}[1]: {'.'.join(dst)} is {target.causality}; only variables with "
                                f"causality 'input' may be the target of a connection")
        for ref, what in ((src, where + "[0]"), (dst, where + "[1]")):
            if infos[ref[0]].variables[ref[1]].type != "Real":
                raise ScenarioError(f"{what}: {'.'.join(ref)} is not Real; only Real variables can be connected")
        if dst in driven:
            raise ScenarioError(f"{where}[1]: {'.'.join(dst)} is already driven by {driven[dst]}")
        driven[dst] = where
    return driven


def _check_signals(scenario, infos, driven) -> None:
    """A signal drives a Real input that no connection drives (adds it to `driven`)."""
    for sig in scenario.signals:
        where = f"signals.{'.'.join(sig.target)}"
        var = infos[sig.target[0]].variable(sig.target[1], where)
        if var.causality != "input" or var.type != "Real":
            raise ScenarioError(f"{where}: a signal drives a Real input; {sig.target[1]} is a {var.type} {var.causality}")
        if sig.target in driven:
            raise ScenarioError(f"{where}: {'.'.join(sig.target)} is already driven by {driven[sig.target]}")
        driven[sig.target] = where


def _check_events(scenario, infos, driven) -> None:
    """An event sets tunable parameters or free inputs, with values of their type."""
    for k, event in enumerate(scenario.events):
        for ref, val in event.set:
            where = f"events[{k}].set.{'.'.join(ref)}"
            _settable(infos[ref[0]], ref[1], where, tunable=True)
            if ref in driven:
                raise ScenarioError(f"{where}: {'.'.join(ref)} is driven by {driven[ref]}; an event cannot set it")
            checked_value(infos[ref[0]], ref[1], val, where)


def _recorded(scenario, infos) -> tuple:
    """The variables of the trace (default every Real, Integer, Enumeration and Boolean output, as
    fmpy records); enveloped ones must be Real and among them."""
    recorded = scenario.output.variables
    if recorded is None:
        recorded = tuple((i, n) for i, info in infos.items() for n, var in info.variables.items()
                         if var.causality == "output" and var.type in RECORDABLE)
    for k, ref in enumerate(recorded):
        var = infos[ref[0]].variable(ref[1], f"output.variables[{k}]")
        if var.type not in RECORDABLE:
            raise ScenarioError(f"output.variables[{k}]: {'.'.join(ref)} is a {var.type}; only Real, Integer, "
                                f"Enumeration and Boolean variables can be recorded")
    for k, ref in enumerate(scenario.output.envelope):
        if ref not in recorded:
            raise ScenarioError(f"output.envelope[{k}]: {'.'.join(ref)} is not a recorded variable; "
                                f"list it in output.variables")
        if infos[ref[0]].variables[ref[1]].type != "Real":
            raise ScenarioError(f"output.envelope[{k}]: {'.'.join(ref)} is not Real; only Real variables have an envelope")
    return tuple(recorded)


def _check_metrics(scenario, infos) -> None:
    """The four signals the metrics read exist."""
    if scenario.metrics is None:
        return
    for key in ("error", "command", "surface", "boundary"):
        ref = getattr(scenario.metrics, key)
        where = f"metrics.{key}"
        if ref[0] not in infos:
            raise ScenarioError(f"{where}: unknown instance '{ref[0]}'; set metrics.{key} to one of "
                                f"your instance.variable names, or metrics: null")
        if infos[ref[0]].variable(ref[1], where).type != "Real":
            raise ScenarioError(f"{where}: {'.'.join(ref)} is not Real; the metrics read Real variables")


def _order(scenario, infos):
    """The given order, else sampled-data instances (all outputs discrete) first, then the fmus order."""
    if scenario.master.order:
        return scenario.master.order

    def sampled(name):
        outs = [v for v in infos[name].variables.values() if v.causality == "output"]
        return bool(outs) and all(v.variability == "discrete" for v in outs)
    names = [i.name for i in scenario.instances]
    return tuple(sorted(names, key=lambda n: (not sampled(n), names.index(n))))


def instance(name: str, info: ModelInfo) -> FMIInstance:
    """An instance of the FMU, of the class of its FMI version and hosted interface."""
    if info.interface == "model-exchange":
        return (FMI3Exchange if info.fmi_version == "3.0" else FMI2Exchange)(name, info)
    return (FMI3Instance if info.fmi_version == "3.0" else FMI2Instance)(name, info)


class System:
    """The instances of a plan, created and destroyed together."""

    def __init__(self, plan: Plan, factory=instance):
        self.plan = plan
        self.factory = factory  # (name, ModelInfo) -> instance; tests pass fakes
        self.instances = {}

    @contextmanager
    def started(self):
        """Instantiate, set parameters and initialise every instance; terminate and free on exit."""
        s = self.plan.scenario
        try:
            for name, info in self.plan.infos.items():
                inst = self.instances[name] = self.factory(name, info)
                inst.instantiate()
                for var, value in self.plan.parameters[name]:
                    inst.set(var, value)
            for inst in self.instances.values():
                inst.initialize(s.master.start_time, s.master.stop_time)
            yield self
            for inst in self.instances.values():
                inst.terminate()
        finally:
            for inst in self.instances.values():
                inst.free()
