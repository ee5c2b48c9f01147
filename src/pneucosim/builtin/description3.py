"""The FMI 3.0 model description of a native FMU, made from its FMI 2.0 one (one table of variables).

The FMI 2.0 description comes from the model's Python class (native.model_description), so every
name, value reference, causality, variability, unit, start, minimum and description is the same in
both versions by construction; only the FMI 3.0 spelling changes:

    <ScalarVariable name=... ><Real start=.. unit=../></ScalarVariable>  ->  <Float64 name=... start=.. unit=../>
    <Integer>, <Boolean>                                                 ->  <Int32>, <Boolean>
    guid                                                                 ->  instantiationToken
    ModelStructure/Outputs/Unknown index (position, 1-based)             ->  Output valueReference
    ModelStructure/Derivatives/Unknown index                             ->  ContinuousStateDerivative valueReference
    ModelStructure/InitialUnknowns/Unknown index                         ->  InitialUnknown valueReference
    <Real derivative=index of the state>                                 ->  <Float64 derivative=its value reference>
    CoSimulation/SourceFiles                                             ->  sources/buildDescription.xml
    ModelExchange (its FMI 2.0 flags)                                    ->  ModelExchange (EXCHANGE's flags)
    numberOfEventIndicators; the indicators' locals (exchange.INDICATORS) ->  EventIndicator valueReference

and FMI 3.0 adds the independent variable `time` (it requires exactly one), with the value reference
after the model's own (fmu_src/c/fmi3_wrapper.c's PC_VR_TIME). Dependencies keep their FMI 2.0 meaning:
an output lists none (no direct feedthrough: outputs change only in a step); an initial unknown has no
dependencies attribute, which FMI 3.0 reads as "depends on every known" (the parameters and starts).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

from . import exchange

TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
COSIMULATION = {  # FMI 3.0 capability flags of the native FMUs (fmi3_wrapper.c)
    "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",  # fmu_state.c
    "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
    "providesPerElementDependencies": "false", "canHandleVariableCommunicationStepSize": "true",
    "maxOutputDerivativeOrder": "0", "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
    "hasEventMode": "false", "providesEvaluateDiscreteStates": "false",
}
EXCHANGE = {  # FMI 3.0 Model Exchange flags (fmi3_wrapper.c; fmu_state.c has no FMU state for ME)
    "needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "false", "canSerializeFMUState": "false",
    "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
    "providesPerElementDependencies": "false", "needsCompletedIntegratorStep": "false",
    "providesEvaluateDiscreteStates": "false",
}
VARIABLE_ATTRIBUTES = ("name", "valueReference", "description", "causality", "variability", "initial")


def _variable(parent: ET.Element, scalar: ET.Element, vr_of_index: dict[int, str]) -> ET.Element:
    kind = scalar[0]
    if kind.tag not in TYPES:
        raise ValueError(f"variable {scalar.get('name')!r}: {kind.tag} has no FMI 3.0 form here")
    attributes = {a: scalar.get(a) for a in VARIABLE_ATTRIBUTES if scalar.get(a) is not None}
    attributes.update(kind.attrib)
    if "derivative" in attributes:  # FMI 2.0: the state's index; FMI 3.0: its value reference
        attributes["derivative"] = vr_of_index[int(attributes["derivative"])]
    return ET.SubElement(parent, TYPES[kind.tag], attributes)


def _structure(root: ET.Element, fmi2: ET.Element, vr_of_index: dict[int, str]) -> None:
    structure = ET.SubElement(root, "ModelStructure")
    old = fmi2.find("ModelStructure")
    for section, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                         ("InitialUnknowns", "InitialUnknown")):
        for unknown in old.findall(f"{section}/Unknown"):
            attributes = {"valueReference": vr_of_index[int(unknown.get("index"))]}
            deps = unknown.get("dependencies")
            if deps is not None:
                attributes["dependencies"] = " ".join(vr_of_index[int(i)] for i in deps.split())
            ET.SubElement(structure, tag, attributes)
    if fmi2.find("ModelExchange") is not None:
        names = {s.get("name"): s.get("valueReference") for s in fmi2.find("ModelVariables").findall("ScalarVariable")}
        for name, _description in exchange.INDICATORS.get(fmi2.get("modelName"), ()):
            ET.SubElement(structure, "EventIndicator", valueReference=names[name])


def from_fmi2(xml: bytes, token: str) -> bytes:
    """The FMI 3.0 modelDescription.xml for the FMI 2.0 one `xml`, with instantiationToken `token`."""
    fmi2 = ET.fromstring(xml)
    head = {k: v for k, v in fmi2.attrib.items() if k not in ("fmiVersion", "guid", "numberOfEventIndicators")}
    root = ET.Element("fmiModelDescription", {"fmiVersion": "3.0", **head, "instantiationToken": token})
    cosim = fmi2.find("CoSimulation")
    if fmi2.find("ModelExchange") is not None:
        ET.SubElement(root, "ModelExchange", {"modelIdentifier": cosim.get("modelIdentifier"), **EXCHANGE})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": cosim.get("modelIdentifier"), **COSIMULATION})
    for section in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        node = fmi2.find(section)
        if node is not None:
            root.append(node)
    for category in root.findall("LogCategories/Category"):
        category.set("description", category.get("description", "").replace("fmi2", "fmi3"))
    variables = ET.SubElement(root, "ModelVariables")
    scalars = fmi2.find("ModelVariables").findall("ScalarVariable")
    vr_of_index = {i: s.get("valueReference") for i, s in enumerate(scalars, 1)}
    for scalar in scalars:
        _variable(variables, scalar, vr_of_index)
    ET.SubElement(variables, "Float64", name="time", valueReference=str(time_reference(xml)),
                  causality="independent", variability="continuous", description="simulation time", unit="s")
    if "s" not in {u.get("name") for u in root.findall("UnitDefinitions/Unit")}:
        units = root.find("UnitDefinitions")
        if units is None:
            units = ET.Element("UnitDefinitions")
            root.insert(1, units)
        ET.SubElement(ET.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    _structure(root, fmi2, vr_of_index)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def time_reference(xml: bytes) -> int:
    """The value reference of `time`: the first after the model's own (they are 0..n-1, ctable.rows)."""
    return len(ET.fromstring(xml).find("ModelVariables").findall("ScalarVariable"))


def build_description(model_identifier: str, c_files: list[str], flags: str) -> bytes:
    """sources/buildDescription.xml: the C files of the binary and how they are compiled."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    files = ET.SubElement(config, "SourceFileSet", language="C99", compilerOptions=flags)
    for name in c_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(config, "Library", name="m", description="the C math library (libm; part of the C runtime on Windows)")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
