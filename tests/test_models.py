"""The scenario and sweep formats as models: the committed JSON Schemas, the editor line, names as paths."""
import json

import jsonschema
import pytest

import pneucosim
from support.paths import ROOT, SCENARIOS
from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.config.yamlio import load, loads
from pneucosim.errors import ScenarioError
from pneucosim.sweeps import spec as sweep


def _kind(path):
    return "sweep" if "base" in loads(path.read_text()) else "scenario"


@pytest.mark.parametrize("kind", ["scenario", "sweep"])
def test_committed_schema_is_the_models_schema(kind, capsys):
    committed = json.loads((ROOT / "schemas" / f"{kind}.schema.json").read_text())
    assert committed == pneucosim.schema(kind), f"regenerate: pneucosim schema {kind} > schemas/{kind}.schema.json"
    assert main(["schema", kind]) == 0
    assert json.loads(capsys.readouterr().out) == committed
    jsonschema.Draft202012Validator.check_schema(committed)


def test_every_shipped_file_names_and_passes_its_schema():
    paths = sorted(SCENARIOS.glob("*.yaml"))
    assert len(paths) >= 8
    for path in paths:
        kind = _kind(path)
        assert path.read_text().splitlines()[0] == f"# yaml-language-server: $schema=../schemas/{kind}.schema.json"
        schema = json.loads((ROOT / "schemas" / f"{kind}.schema.json").read_text())
        jsonschema.validate(load(path), schema)  # raises on the first violation


def test_the_schema_rejects_what_the_loader_rejects(paper_raw):
    """Independent of pydantic's own validation: jsonschema refuses an unknown key and a string step."""
    schema = pneucosim.schema("scenario")
    for bad in ({**paper_raw, "colour": 1}, scenario.set_path(paper_raw, "master.step", "fast"),
                scenario.set_path(paper_raw, "master.algorithm", "gauss")):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(bad, schema)
        with pytest.raises(ScenarioError):
            scenario.parse(bad)


def test_resolved_scenario_is_the_models_dump_with_defaults(paper_raw):
    raw = {k: val for k, val in paper_raw.items() if k not in ("output", "metrics", "name")}
    data = scenario.to_dict(scenario.parse(raw, default_name="x"))
    assert data["name"] == "x" and data["metrics"]["transient"] == 0.0 and data["metrics"]["error"] == "controller.e"
    assert data["output"] == {"interval": None, "variables": None, "envelope": []}
    assert data["master"]["start_time"] == paper_raw["master"].get("start_time", 0.0)


def test_unknown_schema_kind_is_one_line(capsys):
    with pytest.raises(ScenarioError, match="schema: 'x' is not allowed; allowed: scenario, sweep"):
        pneucosim.schema("x")


@pytest.mark.parametrize("name", ["../../../somewhere", "a/b", "a\\b", ".hidden", "..", "", "a\x01b", "tab\there"])
def test_names_that_become_paths_are_plain_file_names(paper_raw, tmp_path, name):
    with pytest.raises(ScenarioError, match=r"^name: .* is not a plain file name") as info:
        scenario.parse({**paper_raw, "name": name})
    assert "\n" not in str(info.value)
    with pytest.raises(ScenarioError, match=r"^fmus\..*: instance names must be identifiers|^fmus.*plain"):
        scenario.parse({**paper_raw, "fmus": {name or "x y": paper_raw["fmus"]["plant"]}})
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"base": str(SCENARIOS / "quickstart.yaml"), "name": name,
                                "grid": {"controller.delta": [1]}}))
    with pytest.raises(ScenarioError, match=r"name: .* is not a plain file name"):
        sweep.read(path)


def test_run_cannot_write_outside_results(paper_raw, tmp_path, monkeypatch, capsys):
    """Before, `name: ../../../somewhere` put the results folder three levels above results/."""
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    (work / "s.yaml").write_text(json.dumps({**paper_raw, "name": "../../../somewhere"}))
    assert main(["run", "s.yaml"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "name: '../../../somewhere' is not a plain file name" in err
    assert not (tmp_path / "somewhere").exists() and not (work / "results").exists()
