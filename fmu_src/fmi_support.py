"""What both FMU classes share: variable tables and error reporting.

- register_all declares the variables from one table per model (name, type, causality, variability,
  unit, text). pythonfmu 0.7.0 has no unit attribute; UnitReal adds it to the <Real> element and the
  build step adds the matching <UnitDefinitions>.
- guarded turns an exception in do_step into a logged error and an unsuccessful step. An exception
  escaping into pythonfmu 0.7.0 is reported as fmi2Fatal, but its handler releases the instance's
  Python objects without forgetting them, and fmi2FreeInstance then releases them a second time: the
  host process crashes later in the garbage collector (seen here; PySlaveInstance.cpp,
  handle_py_exception -> cleanPyObject). A logged error with `return False` is fmi2Discard instead.

Standard library and pythonfmu only: this module ships in the FMU.
"""
import functools

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
             "parameter": Fmi2Causality.parameter, "local": Fmi2Causality.local}
VARIABILITY = {"tunable": Fmi2Variability.tunable, "fixed": Fmi2Variability.fixed,
               "continuous": Fmi2Variability.continuous, "discrete": Fmi2Variability.discrete}


class UnitReal(Real):
    """A pythonfmu Real that also writes its unit."""

    def __init__(self, name, unit=None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        if self.unit:
            node.find("Real").set("unit", self.unit)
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
