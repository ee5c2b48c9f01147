"""What an FMU must answer to each FMI 2.0 co-simulation call: a model of the state machine for the
misuse fuzzer (fmi2.py), written from the FMI 2.0 specification, not from pneucosim's C.

From FMI 2.0 (section 4.2.4, the table of functions by state; 2.1.3 on the statuses):

    state             may call
    instantiated      fmi2SetupExperiment, fmi2EnterInitializationMode, fmi2Set* (parameters with
                      initial exact/approx, inputs), fmi2SetDebugLogging, fmi2Reset, fmi2FreeInstance
    initializationMode  fmi2ExitInitializationMode, fmi2Get*, fmi2Set* (initial exact, inputs), ...
    stepComplete      fmi2DoStep, fmi2Terminate, fmi2Get*, fmi2Set* (inputs, tunable parameters), status
    stepFailed        fmi2Terminate, fmi2Get*, fmi2Get*Status
    terminated        fmi2Get*, fmi2Get*Status
    error             fmi2Get*, fmi2Reset, fmi2FreeInstance (after any fmi2Error)
    fatal             nothing (after fmi2Fatal); freeing it anyway must not crash our binaries

fmi2SetDebugLogging, fmi2Reset and fmi2FreeInstance: in every state but fatal. fmi2DoStep(t, h) must
start where the last step ended (at the start time after initialisation). A status kind the FMU
cannot tell gives fmi2Discard. The FMU state functions, directional and input/output derivatives
and fmi2CancelStep exist only with their capability flags (here all false, as the modelDescription
says): fmi2Error.

FMU states (fmi2GetFMUstate ... fmi2DeSerializeFMUstate, FMI 2.0 section 2.1.8), when the model
description says canGetAndSetFMUstate / canSerializeFMUstate: fmi2GetFMUstate with *FMUstate NULL
makes a new state, with a state of this instance overwrites it; fmi2SetFMUstate puts the instance
back where it was when the state was taken (its state, start, where the next step starts, every
value); fmi2FreeFMUstate of NULL does nothing; fmi2SerializeFMUstate needs the size
fmi2SerializedFMUstateSize gave; fmi2DeSerializeFMUstate takes the bytes of any instance of the same
FMU. pneucosim's stricter rules (fmu_src/c/fmu_state.h): a state pointer of another instance, or any
pointer that is not a live state of this one, truncated or altered bytes, a wrong size and NULL
pointers are refused (fmi2Error, the error state); the functions are not allowed in error (free is)
nor after fmi2Fatal.

pneucosim's documented stricter rules (docs/reliability.md): Real values, the start time and the
step size must be finite, a step size > 0; a Boolean is 0 or 1; NULL arrays with n > 0 are an
error; a step may start within rounding (1e-9 h) of where the last one ended; a missing
capability leaves the state as it was (a host may probe). fmi2SetupExperiment is optional (start 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
INSTANTIATED, INIT, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE, FATAL_STATE = (
    "instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error", "fatal")
BUT_FATAL = {INSTANTIATED, INIT, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE}
ALLOWED = {
    "fmi2SetDebugLogging": BUT_FATAL, "fmi2Reset": BUT_FATAL,
    "fmi2SetupExperiment": {INSTANTIATED}, "fmi2EnterInitializationMode": {INSTANTIATED},
    "fmi2ExitInitializationMode": {INIT}, "fmi2Terminate": {STEP_COMPLETE, STEP_FAILED},
    "fmi2DoStep": {STEP_COMPLETE},
    "get": {INIT, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE},
    "set": {INSTANTIATED, INIT, STEP_COMPLETE},
    "status": {STEP_COMPLETE, STEP_FAILED, TERMINATED},
    "fmu_state": {INSTANTIATED, INIT, STEP_COMPLETE, STEP_FAILED, TERMINATED},
    "fmi2FreeFMUstate": {INSTANTIATED, INIT, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE},
}
UNSUPPORTED = {  # function -> the capability flag (modelDescription) that would allow it
    "fmi2GetFMUstate": "canGetAndSetFMUstate", "fmi2SetFMUstate": "canGetAndSetFMUstate",
    "fmi2FreeFMUstate": "canGetAndSetFMUstate", "fmi2SerializedFMUstateSize": "canSerializeFMUstate",
    "fmi2SerializeFMUstate": "canSerializeFMUstate", "fmi2DeSerializeFMUstate": "canSerializeFMUstate",
    "fmi2GetDirectionalDerivative": "providesDirectionalDerivative",
    "fmi2SetRealInputDerivatives": "canInterpolateInputs",
    "fmi2GetRealOutputDerivatives": "maxOutputDerivativeOrder", "fmi2CancelStep": "canRunAsynchronuously",
}
STATUS_KINDS = {"fmi2GetStatus": None, "fmi2GetRealStatus": "Real", "fmi2GetIntegerStatus": "Integer",
                "fmi2GetBooleanStatus": "Boolean", "fmi2GetStringStatus": "String"}
LAST_SUCCESSFUL_TIME, TERMINATED_KIND = 2, 3  # fmi2StatusKind values
STEP_ROUNDING, EPS = 1e-9, 2.0 ** -52  # a step may start 1e-9*h (+ the rounding of the time) off


@dataclass(frozen=True)
class Variable:
    vr: int
    name: str
    type: str
    causality: str
    variability: str
    initial: str | None
    start: object  # the start value as a Python number, or None

    def settable(self, state: str) -> bool:
        """May fmi2Set* write it in this state (FMI 2.0 4.2.4, the fmi2SetXXX rows)?"""
        if self.variability == "constant" or state not in ALLOWED["set"]:
            return False
        if self.causality == "input":
            return True
        if state == STEP_COMPLETE:
            return self.causality == "parameter" and self.variability == "tunable"
        return self.initial in (("exact", "approx") if state == INSTANTIATED else ("exact",))


def variables(md) -> dict[int, Variable]:
    """value reference -> Variable, from fmpy.read_model_description's result."""
    def start(v):
        if v.start is None:
            return None
        return {"Real": float, "Integer": int, "Boolean": lambda s: int(s in ("true", "1"))}.get(v.type, str)(v.start)
    return {v.valueReference: Variable(v.valueReference, v.name, v.type, v.causality, v.variability, v.initial,
                                       start(v)) for v in md.modelVariables}


@dataclass
class Instance:
    """The oracle's view of one live instance."""

    name: str
    component: int
    logger: bool           # the host gave a logger: refusals must be logged
    logging: bool          # debug logging on, unfiltered: the model's own failure messages are logged too
    state: str = INSTANTIATED
    start: float = 0.0
    end: float = 0.0       # where the next step must start (the end of the last successful one)
    values: dict = field(default_factory=dict)  # vr -> the value set last (parameters and inputs)
    states: dict = field(default_factory=dict)  # address of a stored FMU state -> its Snapshot

    def snapshot(self) -> "Snapshot":
        return Snapshot(self.state, self.start, self.end, dict(self.values))

    def restore(self, snap: "Snapshot"):
        self.state, self.start, self.end, self.values = snap.state, snap.start, snap.end, dict(snap.values)


@dataclass(frozen=True)
class Snapshot:
    """What a stored FMU state brings back."""

    state: str
    start: float
    end: float
    values: dict


def is_legal_value(var: Variable, value) -> bool:
    if var.type == "Real":
        return math.isfinite(value)
    if var.type == "Boolean":
        return value in (0, 1)
    if var.type == "String":
        return value is not None
    return True


def access_problem(inst: Instance, table: dict, kind: str, function: str, vrs, values) -> str | None:
    """Why fmi2Get<kind>/fmi2Set<kind>(vrs, values) is illegal, or None. vrs/values None: NULL arrays."""
    setting = function.startswith("fmi2Set")
    if inst.state not in ALLOWED["set" if setting else "get"]:
        return f"not allowed in {inst.state}"
    n = len(vrs) if vrs is not None else len(values or ())
    if n and (vrs is None or values is None):
        return "NULL array"
    for i, vr in enumerate(vrs or ()):
        var = table.get(vr)
        if var is None or var.type != kind:
            return f"value reference {vr} is not a {kind}"
        if setting and not var.settable(inst.state):
            return f"{var.name} may not be set in {inst.state}"
        if setting and not is_legal_value(var, values[i]):
            return f"{var.name} = {values[i]!r}"
    return None


def step_problem(inst: Instance, t: float, h: float) -> str | None:
    """Why fmi2DoStep(t, h) is illegal, or None."""
    if inst.state not in ALLOWED["fmi2DoStep"]:
        return f"not allowed in {inst.state}"
    if not (math.isfinite(h) and h > 0.0):
        return f"h = {h!r}"
    if not (math.isfinite(t) and math.isfinite(t + h)):
        return f"t = {t!r}"
    if abs(t - inst.end) > STEP_ROUNDING * h + 16 * EPS * abs(inst.end):
        return f"t = {t!r} but the last step ended at {inst.end!r}"
    return None


def lifecycle_problem(inst: Instance, function: str, start_time: float | None = None) -> str | None:
    """Why a lifecycle call (setup, enter/exit, terminate, reset, debug logging) is illegal, or None."""
    if inst.state not in ALLOWED[function]:
        return f"not allowed in {inst.state}"
    if function == "fmi2SetupExperiment" and not math.isfinite(start_time):
        return f"startTime = {start_time!r}"
    return None


def after_lifecycle(inst: Instance, function: str, table: dict, start_time: float | None = None):
    """The state after a legal lifecycle call that succeeded."""
    if function == "fmi2SetupExperiment":
        inst.start = inst.end = start_time
    elif function == "fmi2EnterInitializationMode":
        inst.state = INIT
    elif function == "fmi2ExitInitializationMode":
        inst.state, inst.end = STEP_COMPLETE, inst.start
    elif function == "fmi2Terminate":
        inst.state = TERMINATED
    elif function == "fmi2Reset":
        inst.state, inst.start, inst.end = INSTANTIATED, 0.0, 0.0
        inst.values = start_values(table)


def start_values(table: dict) -> dict:
    """vr -> start value of the variables whose value the oracle can predict (parameters, inputs)."""
    return {vr: v.start for vr, v in table.items() if v.causality in ("parameter", "input") and v.start is not None}


def refused(inst: Instance | None, function: str, status: int, messages: list, keep_state: bool = False) -> str | None:
    """Check an illegal call's answer (fmi2Error and, with a logger, a message naming the function);
    the instance then enters the error state (fatal stays fatal), unless keep_state."""
    if status != ERROR:
        return f"{function}: illegal call returned status {status}, not fmi2Error (3)"
    if inst is not None and inst.logger and not any(s == ERROR and function in m for s, m in messages):
        return f"{function}: refused without an error message naming the function (got {messages})"
    if inst is not None and not keep_state and inst.state != FATAL_STATE:
        inst.state = ERROR_STATE
    return None


def step_result(inst: Instance, t: float, h: float, status: int, messages: list) -> str | None:
    """Check a legal fmi2DoStep's answer: OK/Warning (the step is done) or Discard, the model's failure,
    with a message when its logging is on (the instance is then in stepFailed)."""
    if status in (OK, WARNING):
        inst.end = t + h
        return None
    if status == DISCARD:
        inst.state = STEP_FAILED
        if inst.logging and not messages:
            return "fmi2DoStep: fmi2Discard without any message"
        return None
    return f"fmi2DoStep(t={t!r}, h={h!r}): legal step returned status {status}"


def status_result(inst: Instance, function: str, kind: int, status: int, value) -> str | None:
    """Check a legal fmi2Get*Status answer."""
    if (STATUS_KINDS[function], kind) == ("Real", LAST_SUCCESSFUL_TIME):
        if status != OK or value != inst.end:
            return f"{function}(fmi2LastSuccessfulTime): status {status}, value {value!r}, expected {inst.end!r}"
    elif (STATUS_KINDS[function], kind) == ("Boolean", TERMINATED_KIND):
        if status != OK or value not in (0, 1):
            return f"{function}(fmi2Terminated): status {status}, value {value!r}"
    elif status != DISCARD:
        return f"{function}(kind {kind}): status {status}, expected fmi2Discard (not available)"
    return None
