"""Declaring FMU variables from one table per model: name, type, causality, variability, unit, text.

pythonfmu 0.7.0 has no unit attribute; UnitReal adds it to the <Real> element. The build step adds
the matching <UnitDefinitions>. Standard library and pythonfmu only: this module ships in the FMU.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real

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
