"""The Model Exchange interface of the native FMUs that have one: what their model description adds
beside <CoSimulation> (one binary, one modelIdentifier, as the Modelica Reference FMUs do), in FMI 2.0
and, through description3.py, FMI 3.0.

    <fmiModelDescription numberOfEventIndicators="N">
    <ModelExchange modelIdentifier=.. canGetAndSetFMUstate="false" ..> (before <CoSimulation>)
    ModelVariables: the states that are no variable of the model (LOCALS: the rig's SI position,
                    velocity, bristle deflection and poppet rates), local, after the model's own
                    variables (their value references unchanged); then der(x) for each continuous
                    state x, local, derivative = x's index
                    FMI 3.0 only: each event indicator as a local variable after the der(x) (FMI 3.0's
                    <EventIndicator> names a variable; FMI 2.0 has none), then `time`
    ModelStructure: <Derivatives> (between <Outputs> and <InitialUnknowns>), and the derivatives among
                    the InitialUnknowns

The C side reads the same description (ctable.py: PC_MODEL_EXCHANGE, PC_NX, PC_NZ, PC_VR_der_x).
The plants' and the signal's Model Exchange rules are in their C files (fmu_src/c/pneumatic_cylinder.c,
signal_source.c) and docs/native-fmus.md.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from . import build

# model -> (its continuous states, whose der() the description adds: (state, unit of der, description); the
# number of event indicators)
MODELS = {
    "PneumaticCylinder": ((("y", "mm/s", "dy/dt = v, the derivative of the state y (Model Exchange)"),
                           ("v", "mm/s2", "dv/dt, the piston's acceleration, the derivative of the state v "
                                          "(Model Exchange: with the friction's direction of the last event)")), 1),
    "SignalSource": ((), 0),
    "PneumaticRig": ((("x", "m/s", "dx/dt = x_dot (Model Exchange)"),
                      ("x_dot", "m/s2", "the piston's acceleration (Model Exchange: 0 while it rests at an end stop)"),
                      ("p1", "Pa/s", "dp1/dt (Model Exchange)"), ("p2", "Pa/s", "dp2/dt (Model Exchange)"),
                      ("z", "m/s", "dz/dt, the LuGre bristles' rate (Model Exchange)"),
                      ("opening1", "1/s", "d(opening1)/dt = opening1_rate (Model Exchange)"),
                      ("opening1_rate", "1/s2", "valve 1's poppet acceleration (Model Exchange)"),
                      ("opening2", "1/s", "d(opening2)/dt = opening2_rate (Model Exchange)"),
                      ("opening2_rate", "1/s2", "valve 2's poppet acceleration (Model Exchange)")), 2),
}
# model -> the continuous states that are no variable of its own, added as locals: (name, unit, description)
LOCALS = {
    "PneumaticRig": (("x", "m", "piston position from the head end, the state (Model Exchange; y = 1000*(x - x0) + y_offset)"),
                     ("x_dot", "m/s", "piston velocity, the state (Model Exchange; v = 1000*x_dot)"),
                     ("z", "m", "LuGre bristle deflection, the state (Model Exchange)"),
                     ("opening1_rate", "1/s", "d(opening1)/dt, the state (Model Exchange)"),
                     ("opening2_rate", "1/s", "d(opening2)/dt, the state (Model Exchange)")),
}
# model -> its event indicators' variables in FMI 3.0, in the order of the C model's z[]: (name, description)
INDICATORS = {
    "PneumaticCylinder": (("event_indicator", "the event indicator (Model Exchange): v while the piston "
                                              "slides, |drive| - F_s while it sticks"),),
    "PneumaticRig": (("head_stop", "the event indicator of the head-end stop (Model Exchange): x, or the "
                                   "acceleration that would lift the piston off while it rests there"),
                     ("rod_stop", "the event indicator of the rod-end stop (Model Exchange): stroke - x, or "
                                  "minus the acceleration that would lift the piston off while it rests there")),
}
FLAGS = {"needsExecutionTool": "false", "completedIntegratorStepNotNeeded": "true",
         "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
         "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false",  # fmu_state.c refuses for ME
         "providesDirectionalDerivative": "false"}


def add(root: ET.Element, name: str, c_files: list[str], fmi: int = 2) -> None:
    """Give the FMI 2.0 description `root` of model `name` its Model Exchange interface (nothing for
    the models without one); fmi = 3: with the event indicators' variables, for description3.from_fmi2."""
    if name not in MODELS:
        return
    states, indicators = MODELS[name]
    root.set("numberOfEventIndicators", str(indicators))
    cosim = root.find("CoSimulation")
    me = ET.Element("ModelExchange", {"modelIdentifier": cosim.get("modelIdentifier"), **FLAGS})
    sources = ET.SubElement(me, "SourceFiles")
    for file in c_files:
        ET.SubElement(sources, "File", name=file)
    root.insert(list(root).index(cosim), me)
    variables = root.find("ModelVariables")
    for local, unit, description in LOCALS.get(name, ()):
        vr = len(variables.findall("ScalarVariable"))
        x = ET.SubElement(variables, "ScalarVariable", name=local, valueReference=str(vr), description=description,
                          causality="local", variability="continuous")
        ET.SubElement(x, "Real", unit=unit)
    scalars = variables.findall("ScalarVariable")
    index = {v.get("name"): i for i, v in enumerate(scalars, 1)}
    derivatives = []
    for state, unit, description in states:
        vr = len(variables.findall("ScalarVariable"))
        der = ET.SubElement(variables, "ScalarVariable", name=f"der({state})", valueReference=str(vr),
                            description=description, causality="local", variability="continuous")
        ET.SubElement(der, "Real", unit=unit, derivative=str(index[state]))
        derivatives.append(len(variables.findall("ScalarVariable")))
    for indicator, description in INDICATORS.get(name, ()) if fmi == 3 else ():
        vr = len(variables.findall("ScalarVariable"))
        z = ET.SubElement(variables, "ScalarVariable", name=indicator, valueReference=str(vr),
                          description=description, causality="local", variability="continuous")
        ET.SubElement(z, "Real", unit="1")  # "1": its unit changes with the mode (docs/model.md#units)
    locals_ = [index[local] for local, _unit, _text in LOCALS.get(name, ())]
    if derivatives:
        _structure(root.find("ModelStructure"), derivatives, locals_)
    _units(root)


def _units(root: ET.Element) -> None:
    """The unit definitions of the units the added variables use (build.UNITS), in the build's sorted order."""
    units = root.find("UnitDefinitions")
    used = {r.get("unit") for v in root.find("ModelVariables") for r in v if r.get("unit")}
    have = {u.get("name"): u for u in units}
    for unit in used - set(have):
        have[unit] = ET.Element("Unit", name=unit)
        ET.SubElement(have[unit], "BaseUnit", build.UNITS[unit])
    for child in list(units):
        units.remove(child)
    units.extend(have[u] for u in sorted(have))


def _structure(structure: ET.Element, derivatives: list[int], locals_: list[int]) -> None:
    """<Derivatives>; the added states (calculated at initialisation) and the derivatives as InitialUnknowns."""
    node = ET.Element("Derivatives")
    for i in derivatives:
        ET.SubElement(node, "Unknown", index=str(i))
    outputs = structure.find("Outputs")
    structure.insert(0 if outputs is None else list(structure).index(outputs) + 1, node)
    initial = structure.find("InitialUnknowns")
    if initial is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
    for i in locals_ + derivatives:
        ET.SubElement(initial, "Unknown", index=str(i))
