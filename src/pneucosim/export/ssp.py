"""Export a scenario's system as an SSP 1.0 archive (System Structure and Parameterization).

    SystemStructure.ssd        one System: a Component per FMU instance and per signal with its
                               Connectors (connected inputs, every output, the bound parameters)
                               and a ParameterBinding to its parameter set; Connections;
                               OMSimulator's annotation of the system (its type and step, _oms_system);
                               DefaultExperiment (start, stop) with the master settings (algorithm,
                               step) as an annotation
    resources/<Model>.fmu      each FMU file once (instances of the same FMU share it)
    resources/<component>.ssv  the component's parameters by their FMU names (`delta`), one
                               ParameterSet named after the scenario in each

Each entry of scenario.signals becomes a SignalSource instance (fmu_src/signal_source.py) named
`source_<instance>_<input>`, connected to its target input. The source's output after doStep(t, h)
is f(t + h), so a Jacobi master gives the target r(t_k) at step k, as pneucosim's master-side signal
does. SSP 1.0 has no timed events: a scenario with events is refused (ScenarioError).

validate() checks an archive against the SSP 1.0 schemas that fmpy ships; fmpy_options() gives the
arguments fmpy.ssp.simulate_ssp needs, which reads neither the ParameterBindings nor a step size
from the SSD itself. See docs/ssp.md.
"""
from __future__ import annotations

import os
import zipfile
from importlib import metadata
from pathlib import Path

from lxml import etree

from ..config import checks
from ..config.scenario import Scenario
from ..config.signals import source_parameters
from ..errors import BuildError, ScenarioError
from ..files import check_target
from ..cosim.system import plan as make_plan
from ..builtin import kinds
from ..fmi.model import model_info

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "pc": "urn:pneucosim:ssp:1",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
MASTER_ANNOTATION = "org.pneucosim.master"
OMS_ANNOTATION = "org.openmodelica"  # OMSimulator's vendor annotation (_oms_system)
SOURCE_MODEL = "SignalSource"
ZIP_DATE = (2000, 1, 1, 0, 0, 0)  # fixed entry dates: the same scenario gives the same archive
PORT_TYPES = ("Real", "Integer", "Boolean")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def export(scenario: Scenario, out: Path, fmu_dir: Path | None = None, overwrite: bool = True) -> Path:
    """Write the scenario's system as an SSP 1.0 archive at `out` (atomically); returns the path.

    Raises ScenarioError for what SSP cannot express (events) or what the scenario gets wrong
    (checked against the FMUs as `pneucosim validate` does), then, unless overwrite, for an existing
    out (errors.OutputExistsError); BuildError if the result does not validate against the SSP 1.0
    schemas (a bug).
    """
    if scenario.events:
        raise ScenarioError(f"events: SSP 1.0 has no timed events, so a scenario with events "
                            f"({len(scenario.events)}) cannot be exported; remove them, e.g. --set 'events=[]'")
    plan = make_plan(scenario, fmu_dir)
    components = _components(plan, fmu_dir)
    resources = _resources(components)
    ssd = _ssd(plan, components, resources)
    out = Path(out)
    check_target(out, overwrite, folder=False)  # after the input's checks: bad input is said first
    out.parent.mkdir(parents=True, exist_ok=True)
    staged = out.with_name(f".{out.name}.tmp")
    try:
        with zipfile.ZipFile(staged, "w", zipfile.ZIP_DEFLATED) as z:
            _write(z, "SystemStructure.ssd", _xml(ssd))
            for name, info, values, _ in components:
                if values:
                    _write(z, _ssv_name(name), _xml(_ssv(scenario.name, name, info, values)))
            for path, name in resources.items():
                _write(z, name, Path(path).read_bytes())
        problems = validate(staged)
        if problems:
            raise BuildError(f"{out}: the exported SSP does not validate: {problems[0]}")
        os.replace(staged, out)
    finally:
        staged.unlink(missing_ok=True)
    return out


def _components(plan, fmu_dir):
    """[(name, ModelInfo, {variable: value}, inputs)] for the instances, then the signal sources.

    inputs: the connected inputs, (input, (source instance, source output)) in scenario order.
    """
    s = plan.scenario
    feeds = {name: [] for name in plan.infos}
    for src, dst in s.connections:
        feeds[dst[0]].append((dst[1], src))
    out = [(name, plan.infos[name], dict(plan.parameters[name]), feeds[name]) for name in plan.infos]
    if s.signals:
        info = model_info(kinds.builtin(SOURCE_MODEL, fmu_dir, s.master.fmu_kind, s.master.fmi_version))
        taken = list(plan.infos)
        for sig in s.signals:
            name = _source_name(sig.target, taken)
            taken.append(name)
            values = source_parameters(dict(sig.spec), f"signals.{'.'.join(sig.target)}")
            out.append((name, info, values, []))
            feeds[sig.target[0]].append((sig.target[1], (name, "y")))
    return out


def _source_name(target, taken) -> str:
    """A unique component name for the source of `target`, not a prefix of another name nor
    prefixed by one (fmpy.ssp applies a parameter `a.x` to every component whose name starts
    with `a`)."""
    instance, variable = target
    candidates = [f"source_{instance}_{variable}", f"{variable}_source_{instance}",
                  *(f"source{n}_{instance}_{variable}" for n in range(2, 100))]
    for name in candidates:
        if not any(name.startswith(t) or t.startswith(name) for t in taken):
            return name
    return next(name for name in candidates if name not in taken)


def _resources(components) -> dict:
    """FMU file -> archive name under resources/, one entry per distinct file."""
    names = {}
    for component, info, _, _ in components:
        checks.file_name(component, f"SSP component {component!r}")  # names of .ssv files in the archive
        path = str(info.path)
        checks.file_name(info.path.stem, f"fmu {path!r}: its archive name")
        if path not in names:
            stem, n = info.path.stem, 1
            while f"resources/{stem}.fmu" in names.values():
                n += 1
                stem = f"{info.path.stem}_{n}"
            names[path] = f"resources/{stem}.fmu"
    return names


def _ssd(plan, components, resources):
    """The SystemStructureDescription element."""
    s = plan.scenario
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: NS[k] for k in ("ssd", "ssc")},
                         version="1.0", name=s.name, generationTool=f"pneucosim {metadata.version('pneucosim')}")
    if s.description:
        root.set("description", s.description)
    system = etree.SubElement(root, _q("ssd", "System"), name=s.name)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    connections = etree.SubElement(system, _q("ssd", "Connections"))
    for name, info, values, inputs in components:
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=name,
                                type="application/x-fmu-sharedlibrary", source=resources[str(info.path)])
        ports = [(v, "input") for v, _ in inputs]
        ports += [(n, "output") for n, var in info.variables.items()
                  if var.causality == "output" and var.type in PORT_TYPES]
        ports += [(n, "parameter") for n in values if info.variables[n].causality == "parameter"]
        if ports:
            connectors = etree.SubElement(comp, _q("ssd", "Connectors"))
            for variable, kind in ports:
                connector = etree.SubElement(connectors, _q("ssd", "Connector"), name=variable, kind=kind)
                etree.SubElement(connector, _q("ssc", info.variables[variable].type))
        if values:
            bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            etree.SubElement(bindings, _q("ssd", "ParameterBinding"), source=_ssv_name(name))
        for variable, (src, out) in inputs:
            etree.SubElement(connections, _q("ssd", "Connection"), startElement=src, startConnector=out,
                             endElement=name, endConnector=variable)
    if not len(connections):
        system.remove(connections)
    _oms_system(system, plan.scenario.master.step)
    _default_experiment(root, plan)
    return root


def _oms_system(system, step: float) -> None:
    """OMSimulator's annotation of a weakly coupled system, as OMSimulator 3.0 exports one: its SSP import
    takes a root system's type from it (Model::getSystemType: the first ssc:Annotation of the system's
    ssd:Annotations, of type org.openmodelica, holding oms:Annotations/oms:SimulationInformation; a
    FixedStepMaster makes it a co-simulation (WC) system) and fails without it ('[NewSystem] internal
    error'). Other importers skip a vendor annotation they do not know (SSP 1.0, 1.5.4)."""
    notes = etree.SubElement(system, _q("ssd", "Annotations"))
    note = etree.SubElement(notes, _q("ssc", "Annotation"), type=OMS_ANNOTATION)
    oms = etree.SubElement(note, _q("oms", "Annotations"), nsmap={"oms": NS["oms"]})
    info = etree.SubElement(oms, _q("oms", "SimulationInformation"))
    etree.SubElement(info, _q("oms", "FixedStepMaster"), description="oms-ma", stepSize=repr(step),
                     absoluteTolerance="0.0001", relativeTolerance="0.0001")


def _default_experiment(root, plan):
    """DefaultExperiment with start and stop time; the master settings as a pneucosim annotation."""
    m = plan.scenario.master
    exp = etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(m.start_time),
                           stopTime=repr(m.stop_time))
    notes = etree.SubElement(exp, _q("ssd", "Annotations"))
    note = etree.SubElement(notes, _q("ssc", "Annotation"), type=MASTER_ANNOTATION)
    etree.SubElement(note, _q("pc", "Master"), nsmap={"pc": NS["pc"]}, algorithm=m.algorithm,
                     step=repr(m.step), order=" ".join(plan.order))


def _ssv_name(component: str) -> str:
    return f"resources/{component}.ssv"


def _ssv(set_name, component, info, values):
    """A component's ParameterSet: its values by FMU variable name, typed as the variable."""
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"]}, version="1.0", name=set_name)
    parameters = etree.SubElement(root, _q("ssv", "Parameters"))
    for variable, value in values.items():
        kind = info.variables[variable].type
        if kind not in PORT_TYPES:
            raise ScenarioError(f"fmus.{component}.parameters.{variable}: a {kind} cannot be exported")
        text = repr(float(value)) if kind == "Real" else \
            str(int(value)) if kind == "Integer" else str(bool(value)).lower()
        p = etree.SubElement(parameters, _q("ssv", "Parameter"), name=variable)
        etree.SubElement(p, _q("ssv", kind), value=text)
    return root


def _xml(element) -> bytes:
    return etree.tostring(element, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def _write(z: zipfile.ZipFile, name: str, data: bytes):
    item = zipfile.ZipInfo(name, ZIP_DATE)
    item.compress_type = zipfile.ZIP_DEFLATED
    z.writestr(item, data)


def _schema(name: str):
    import fmpy.ssp
    return etree.XMLSchema(file=str(Path(fmpy.ssp.__file__).parent / "schema" / name))


def validate(path: Path) -> list[str]:
    """Problems of an SSP archive against the SSP 1.0 schemas (SSD and every referenced SSV) and
    its references (component and parameter sources present in the archive); [] when valid."""
    try:
        with zipfile.ZipFile(path) as z:
            files = {name: z.read(name) for name in z.namelist()}
    except (OSError, zipfile.BadZipFile) as exc:
        return [f"{path}: not a readable zip archive: {exc}"]
    if "SystemStructure.ssd" not in files:
        return [f"{path}: no SystemStructure.ssd at the top level"]
    problems = []
    ssd = _check(files["SystemStructure.ssd"], "SystemStructure.ssd",
                 "SystemStructureDescription.xsd", problems)
    if ssd is None:
        return problems
    for comp in ssd.iterfind(".//ssd:Component", NS):
        if comp.get("source") not in files:
            problems.append(f"component {comp.get('name')}: source {comp.get('source')} is not in the archive")
    for binding in ssd.iterfind(".//ssd:ParameterBinding", NS):
        source = binding.get("source")
        if source is not None and source not in files:
            problems.append(f"parameter binding: source {source} is not in the archive")
        elif source is not None:
            _check(files[source], source, "SystemStructureParameterValues.xsd", problems)
    return problems


def _check(data: bytes, name: str, schema: str, problems: list):
    """Parse and validate one XML file; appends problems, returns the root or None."""
    try:
        root = etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        problems.append(f"{name}: not well-formed XML: {exc}")
        return None
    checker = _schema(schema)
    if not checker.validate(root):
        problems += [f"{name} line {e.line}: {e.message}" for e in checker.error_log]
    return root


def fmpy_options(path: Path) -> dict:
    """Keyword arguments for fmpy.ssp.simulate_ssp(path, **options) that run the exported system as
    exported: start and stop time, the step, and the parameter set with typed values.

    fmpy 0.3.32 applies only the parameter_set it is given (not the SSD's ParameterBindings), by
    hierarchical names (`controller.delta`), and sets a Boolean to `value != 0.0`: the component
    bindings' names are prefixed and the values converted here.
    """
    from fmpy.ssp.ssd import ParameterSet, read_ssd
    ssd = read_ssd(str(path))  # validates the SSD and the SSV
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", NS)
    master = None if exp is None else exp.find(f".//ssc:Annotation[@type='{MASTER_ANNOTATION}']/pc:Master", NS)
    if master is None:
        raise ScenarioError(f"{path}: no {MASTER_ANNOTATION} annotation (not exported by pneucosim?)")
    convert = {"Real": float, "Integer": int, "Boolean": lambda text: text in ("true", "1")}
    parameters = []
    for element in [ssd.system, *ssd.system.elements]:  # component bindings hold bare names
        prefix = "" if element is ssd.system else element.name + "."
        for binding in element.parameterBindings:
            for values in binding.parameterValues:
                for p in values.parameters:
                    p.name, p.value = prefix + (binding.prefix or "") + p.name, convert[p.type](p.value)
                    parameters.append(p)
    return {"start_time": float(exp.get("startTime")), "stop_time": float(exp.get("stopTime")),
            "step_size": float(master.get("step")),
            "parameter_set": ParameterSet(name=root.get("name"), parameters=parameters)}
