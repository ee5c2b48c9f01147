"""The Model Exchange interface of the native FMUs that have one: what their model description adds
beside <CoSimulation> (one binary, one modelIdentifier, as the Modelica Reference FMUs do), in FMI 2.0
and, through description3.py, FMI 3.0.

    <fmiModelDescription numberOfEventIndicators="N">
    <ModelExchange modelIdentifier=.. canGetAndSetFMUstate="false" ..> (before <CoSimulation>)
    ModelVariables: der(x) for each continuous state x, local, derivative = x's index, appended after
                    the model's own variables (their value references unchanged)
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

# model -> (its continuous states, whose der() the description adds: (state, unit of der, description); the
# number of event indicators)
MODELS = {
    "PneumaticCylinder": ((("y", "mm/s", "dy/dt = v, the derivative of the state y (Model Exchange)"),
                           ("v", "mm/s2", "dv/dt, the piston's acceleration, the derivative of the state v "
                                          "(Model Exchange: with the friction's direction of the last event)")), 1),
    "SignalSource": ((), 0),
}
# model -> its event indicators' variables in FMI 3.0, in the order of the C model's z[]: (name, description)
INDICATORS = {
    "PneumaticCylinder": (("event_indicator", "the event indicator (Model Exchange): v while the piston "
                                              "slides, |drive| - F_s while it sticks"),),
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
        ET.SubElement(z, "Real")
    if derivatives:
        _structure(root.find("ModelStructure"), derivatives)


def _structure(structure: ET.Element, derivatives: list[int]) -> None:
    node = ET.Element("Derivatives")
    for i in derivatives:
        ET.SubElement(node, "Unknown", index=str(i))
    outputs = structure.find("Outputs")
    structure.insert(0 if outputs is None else list(structure).index(outputs) + 1, node)
    initial = structure.find("InitialUnknowns")
    if initial is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
    for i in derivatives:
        ET.SubElement(initial, "Unknown", index=str(i))
