"""The Model Exchange interface of the native FMUs that have one: what their FMI 2.0 model description
adds beside <CoSimulation> (one binary, one modelIdentifier, as the Modelica Reference FMUs do).

    <fmiModelDescription numberOfEventIndicators="N">
    <ModelExchange modelIdentifier=.. canGetAndSetFMUstate="false" ..> (before <CoSimulation>)
    ModelVariables: der(x) for each continuous state x, local, derivative = x's index, appended after
                    the model's own variables (their value references unchanged)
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
FLAGS = {"needsExecutionTool": "false", "completedIntegratorStepNotNeeded": "true",
         "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
         "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false",  # fmu_state.c refuses for ME
         "providesDirectionalDerivative": "false"}


def add(root: ET.Element, name: str, c_files: list[str]) -> None:
    """Give the FMI 2.0 description `root` of model `name` its Model Exchange interface (nothing for
    the models without one)."""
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
