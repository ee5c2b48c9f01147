"""Building, caching and validating the built-in FMUs."""
import json
import xml.etree.ElementTree as ET
import zipfile

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from pneucosim.errors import FMUNotFoundError
from pneucosim.builtin import build as fmus
from pneucosim.builtin.kinds import resolve

pytestmark = pytest.mark.integration
NAMES = list(fmus.BUILTIN)


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validate_fmu_finds_no_problems(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", NAMES)
def test_every_variable_has_a_description_and_defined_units(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    assert all(v.description for v in md.modelVariables)
    defined = {u.name for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables if v.unit}
    assert used and used <= defined


@pytest.mark.parametrize("name", NAMES)
def test_model_structure_lists_outputs_as_initial_unknowns(fmu_dir, name):
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    outputs = [i for i, v in enumerate(root.find("ModelVariables"), 1) if v.get("causality") == "output"]
    structure = root.find("ModelStructure")
    assert [int(u.get("index")) for u in structure.find("Outputs")] == outputs
    assert [int(u.get("index")) for u in structure.find("InitialUnknowns")] == outputs
    assert all(u.get("dependencies") == "" for u in structure.find("Outputs"))


def test_each_fmu_runs_alone_under_simulate_fmu(fmu_dir):
    plant = simulate_fmu(str(fmu_dir / "PneumaticCylinder.fmu"), stop_time=0.5, output_interval=1e-3,
                         start_values={"y0": 0.5})
    assert len(plant) == 501 and plant["y"][0] == 0.5 and plant["y"][-1] != 0.5
    ctl = simulate_fmu(str(fmu_dir / "SlidingModeController.fmu"), stop_time=0.1, output_interval=1e-3,
                       start_values={"delta": 10.0})
    assert ctl["w"][-1] == pytest.approx(0.005 * 500 + 0.1 * 1000)  # w with every signal at zero


def test_cache_reuses_an_unchanged_build_and_rebuilds_a_stale_one(tmp_path):
    path = fmus.ensure_built("PneumaticCylinder", tmp_path)
    stamp = path.stat().st_mtime_ns
    assert fmus.ensure_built("PneumaticCylinder", tmp_path).stat().st_mtime_ns == stamp
    (tmp_path / "PneumaticCylinder.fmu.json").write_text(json.dumps({"source_hash": "stale"}))
    assert fmus.ensure_built("PneumaticCylinder", tmp_path).stat().st_mtime_ns != stamp
    assert json.loads((tmp_path / "PneumaticCylinder.fmu.json").read_text())["source_hash"] == \
        fmus.source_hash(fmus.BUILTIN["PneumaticCylinder"])


def test_guid_follows_the_sources(fmu_dir):
    md = read_model_description(str(fmu_dir / "PneumaticCylinder.fmu"))
    digest = fmus.source_hash(fmus.BUILTIN["PneumaticCylinder"])
    import uuid
    assert md.guid == "{%s}" % uuid.uuid5(uuid.NAMESPACE_URL, "pneucosim:" + digest)


def test_resolve_rejects_an_unknown_name(tmp_path):
    with pytest.raises(FMUNotFoundError, match="not a built-in model .* no such file"):
        resolve("NoSuchModel", tmp_path)


@pytest.mark.parametrize("name", NAMES)
def test_docs_variable_table_matches_the_model_description(fmu_dir, name):
    from support.paths import ROOT
    text = (ROOT / "docs" / "fmu-variables.md").read_text()
    table = text.split(f"## {name}\n", 1)[1].split("\n\n", 2)[1]
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        rows[cells[0].strip("`")] = (cells[1], cells[2], cells[4])  # causality, variability, unit
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    assert rows == {v.name: (v.causality, v.variability, v.unit or "") for v in md.modelVariables}


def test_the_dead_time_declares_its_minimum_and_a_negative_one_is_bad_input(fmu_dir, capsys):
    from support.paths import SCENARIOS
    from pneucosim.cli import main
    md = read_model_description(str(fmu_dir / "PneumaticCylinder.fmu"))
    assert {v.name: v.min for v in md.modelVariables}["dead_time"] == "0"
    assert main(["validate", str(SCENARIOS / "quickstart.yaml"), "--set", "plant.dead_time=-1e-4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["pneucosim: error: fmus.plant.parameters.dead_time: dead_time must be >= 0, got -0.0001"]
    assert main(["validate", str(SCENARIOS / "quickstart.yaml"), "--set", "plant.dead_time=0", "--quiet"]) == 0


@pytest.mark.parametrize("name", NAMES)
def test_the_pythonfmu_fmus_need_no_execution_tool(fmu_dir, name):
    """They carry their model and need a CPython runtime, not a tool: "false", which PyFMI requires."""
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.find("CoSimulation").get("needsExecutionTool") == "false"


def test_the_cache_follows_the_toolchain(tmp_path, monkeypatch):
    """A build made before mingw-w64 was installed keeps pythonfmu's win64 binary; once mingw-w64 is
    there it is stale and the rebuild carries the win64 loader (and the other way round)."""
    from pneucosim.builtin import standalone
    mingw = standalone.mingw()
    if mingw is None:
        pytest.skip("mingw-w64 is not installed")
    monkeypatch.setattr(standalone, "mingw", lambda: None)
    path = fmus.ensure_built("SignalSource", tmp_path)
    assert json.loads((tmp_path / "SignalSource.fmu.json").read_text())["win64"] == "pythonfmu"
    assert fmus.ensure_built("SignalSource", tmp_path).stat().st_mtime_ns == path.stat().st_mtime_ns
    monkeypatch.setattr(standalone, "mingw", lambda: mingw)  # mingw-w64 arrives
    fmus.ensure_built("SignalSource", tmp_path)
    assert json.loads((tmp_path / "SignalSource.fmu.json").read_text())["win64"] == "loader"
    monkeypatch.setattr(standalone, "mingw", lambda: None)  # and goes again
    fmus.ensure_built("SignalSource", tmp_path)
    assert json.loads((tmp_path / "SignalSource.fmu.json").read_text())["win64"] == "pythonfmu"
