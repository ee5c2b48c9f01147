"""The exported SSP carries what OMSimulator's import needs: the annotation from which it takes the root
system's type (issue 24, item 4). OMSimulator is not installable here (NOTES.md), so the archive is
checked against OMSimulator 3.0's own export of a weakly coupled system and against a restatement of
its import rule (src/OMSimulatorLib/Model.cpp, Model::getSystemType and getSystemTypeHelper)."""
import copy
import zipfile

from lxml import etree

from pneucosim.config import scenario
from pneucosim.export import ssp

OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"  # OMSimulator's schema URI
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon", "oms": OMS}
# What OMSimulator 3.0 writes for a weakly coupled root system stepped at 1 ms (its testsuite's exports):
#   <ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations><oms:SimulationInformation>
#     <oms:FixedStepMaster description="oms-ma" stepSize="0.001000" absoluteTolerance="0.000100"
#                          relativeTolerance="0.000100" /> ...
OMS_EXPORT_ATTRIBUTES = {"description", "stepSize", "absoluteTolerance", "relativeTolerance"}


def _oms_system_type(system) -> str:
    """OMSimulator's rule for the type of a root ssd:System of an SSP 1.0 file: 'none' (its import then fails
    with '[NewSystem] internal error'), 'wc' (co-simulation) or 'sc' (model exchange)."""
    kind = "none"
    for child in system:
        if child.tag != f"{{{NS['ssd']}}}Annotations":
            continue
        note = child.find("ssc:Annotation", NS)  # pugixml's child(): the first one only
        if note is None or note.get("type") != "org.openmodelica":
            continue
        for info in note.find("oms:Annotations", NS).findall("oms:SimulationInformation", NS):
            kind = "wc"  # getSystemTypeHelper's default once the element is there
            if any((info.find(f"oms:{tag}", NS) is not None and info.find(f"oms:{tag}", NS).get("description"))
                   for tag in ("VariableStepSolver", "FixedStepSolver")):
                kind = "sc"
    return kind


def test_the_root_system_has_omsimulators_annotation(paper_raw, fmu_dir, tmp_path):
    raw = copy.deepcopy(paper_raw)
    raw["master"].update(algorithm="jacobi", step=2.5e-4)
    raw["master"].pop("order", None)
    path = ssp.export(scenario.parse(raw), tmp_path / "paper.ssp", fmu_dir)
    assert ssp.validate(path) == []  # the vendor annotation keeps the archive valid SSP 1.0
    with zipfile.ZipFile(path) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    system = root.find("ssd:System", NS)
    assert _oms_system_type(system) == "wc"
    master = system.find("ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/"
                         "oms:SimulationInformation/oms:FixedStepMaster", NS)
    assert set(master.attrib) == OMS_EXPORT_ATTRIBUTES and master.get("description") == "oms-ma"
    assert float(master.get("stepSize")) == 2.5e-4  # the scenario's communication step


def test_the_rule_fails_on_an_archive_without_it():
    """The restated rule gives 'none' for a system without the annotation, as OMSimulator's import did on
    the archives before it (docs/interop.md), and 'sc' for a solver annotation."""
    bare = etree.fromstring(f'<ssd:System xmlns:ssd="{NS["ssd"]}" name="s"><ssd:Elements/></ssd:System>')
    assert _oms_system_type(bare) == "none"
    sc = etree.fromstring(
        f'<ssd:System xmlns:ssd="{NS["ssd"]}" xmlns:ssc="{NS["ssc"]}" xmlns:oms="{OMS}" name="s"><ssd:Annotations>'
        '<ssc:Annotation type="org.openmodelica"><oms:Annotations><oms:SimulationInformation>'
        '<oms:VariableStepSolver description="cvode"/></oms:SimulationInformation></oms:Annotations>'
        '</ssc:Annotation></ssd:Annotations></ssd:System>')
    assert _oms_system_type(sc) == "sc"
