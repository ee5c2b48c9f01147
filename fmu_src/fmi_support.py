"""What both FMU classes share: variable tables and error reporting.

- register_all declares the variables from one table per model (name, type, causality, variability,
  unit, text). pythonfmu 0.7.0 has no unit attribute; UnitReal adds it to the <Real> element and the
  build step adds the matching <UnitDefinitions>. pythonfmu writes a start value with 16 significant
  digits, which do not always give the float back (the rig's F_s); UnitReal then writes its repr.
- FastAccess replaces pythonfmu's get_real/set_real, which test every variable with isinstance
  against an ABC, by lookups in tables built once by register_all. Per call they only copy: get_real
  keeps one operator.attrgetter per distinct list of value references (the host asks for the same
  lists on every step) and returns the attributes as a list (pythonfmu's bridge accepts only a list;
  it converts each item with PyFloat_AsDouble, which takes ints too), set_real assigns by name.
- default_experiment gives each class its DefaultExperiment (pythonfmu writes a class attribute
  `default_experiment`): start 0, the model's stop time and the step STEP = 1 ms, at which the start
  values track cleanly (the controller's delta, smc.START_CONTROLLER).
- guarded turns an exception in do_step into a logged error and an unsuccessful step. An exception
  escaping into pythonfmu 0.7.0 is reported as fmi2Fatal, but its handler releases the instance's
  Python objects without forgetting them, and fmi2FreeInstance then releases them a second time: the
  host process crashes later in the garbage collector (seen here; PySlaveInstance.cpp,
  handle_py_exception -> cleanPyObject). A logged error with `return False` is fmi2Discard instead.

Standard library and pythonfmu only: this module ships in the FMU.
"""
import functools
import operator

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
             "parameter": Fmi2Causality.parameter, "local": Fmi2Causality.local}
VARIABILITY = {"tunable": Fmi2Variability.tunable, "fixed": Fmi2Variability.fixed,
               "continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete}


STEP = 1.0e-3  # s: the DefaultExperiment's stepSize of every built-in FMU


def default_experiment(stop_time):
    """The DefaultExperiment of a built-in model: [0, stop_time] in steps of STEP."""
    return DefaultExperiment(start_time=0.0, stop_time=float(stop_time), step_size=STEP)


class UnitReal(Real):
    """A pythonfmu Real that also writes its unit."""

    def __init__(self, name, unit=None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        real = node.find("Real")
        if self.unit:
            real.set("unit", self.unit)
        start = real.get("start")
        if start is not None and float(start) != self.start:  # pythonfmu writes 16 digits: 17 if they are needed
            real.set("start", repr(float(self.start)))
        return node


def register_all(slave, table):
    """Register every row (name, kind, causality, variability, unit, description) on the slave.

    kind is "Real", "Integer" or "Boolean"; the slave must already hold an attribute of that name.
    """
    for name, kind, causality, variability, unit, description in table:
        options = dict(causality=CAUSALITY[causality], variability=VARIABILITY[variability],
                       description=description)
        if kind == "Real":
            slave.register_variable(UnitReal(name, unit=unit, **options))
        else:
            slave.register_variable({"Integer": Integer, "Boolean": Boolean}[kind](name, **options))
    reals = [(vr, var) for vr, var in slave.vars.items() if isinstance(var, Real)]
    slave._real_names = {vr: var.name for vr, var in reals}
    slave._real_settable = {vr: var.name for vr, var in reals if var.setter is not None}
    slave._real_readers = {}  # tuple of value references -> operator.attrgetter of their names


class FastAccess:
    """Mixin for an Fmi2Slave whose variables were declared with register_all."""

    def get_real(self, vrs):
        key = tuple(vrs)
        if not key:
            return []
        read = self._real_readers.get(key) or self._reader(key)
        return [read(self)] if len(key) == 1 else list(read(self))

    def _reader(self, key):
        """The attrgetter of those Reals, built once per distinct tuple of value references."""
        try:
            names = [self._real_names[vr] for vr in key]
        except KeyError as exc:
            raise TypeError(f"Variable with valueReference={exc.args[0]} is not of type Real!") from None
        read = self._real_readers[key] = operator.attrgetter(*names)
        return read

    def set_real(self, vrs, values):
        names = self._real_settable
        try:
            for vr, value in zip(vrs, values):
                setattr(self, names[vr], value)
        except KeyError as exc:
            raise TypeError(f"Variable with valueReference={exc.args[0]} is not a settable Real!") from None


def guarded(step):
    """Decorate do_step: an exception becomes an error log message and a failed (False) step."""
    @functools.wraps(step)
    def wrapper(self, current_time, step_size):
        try:
            return step(self, current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - every error must reach the host as a status
            self.log(f"{type(exc).__name__}: {exc}", Fmi2Status.error)
            return False
    return wrapper
