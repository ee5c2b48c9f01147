"""The Python API: the README's example runs, run() writes nothing without out= and the CLI's folder with
it, the in-memory trace equals trace.csv, a results folder is never a mix of two runs."""
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import pneucosim
from support.paths import ROOT, SCENARIOS
from pneucosim.cli import main
from pneucosim.config import yamlio
from pneucosim.cosim.recorder import read_trace
from pneucosim.errors import ScenarioError, SimulationError

pytestmark = pytest.mark.integration
RUN_FILES = {"trace.csv", "events.csv", "metrics.json", "scenario.resolved.yaml", "manifest.json", "figure.png"}
SHORT = {"master.stop_time": 1.0, "metrics.transient": 0.5}


def test_the_readme_example_runs_as_printed(tmp_path, fmu_dir):
    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    (tmp_path / "scenarios").symlink_to(SCENARIOS)
    env = {**os.environ, "PNEUCOSIM_FMU_DIR": str(fmu_dir)}
    proc = subprocess.run([sys.executable, "-c", block], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^\d+ rows, y\(end\) = -?\d+\.\d{3} mm$", proc.stdout, re.M), proc.stdout
    assert RUN_FILES <= {p.name for p in (tmp_path / "results" / "quickstart-delta10").iterdir()}


def test_run_without_out_writes_nothing_and_keeps_the_trace_in_memory(tmp_path, monkeypatch, paper_raw):
    monkeypatch.chdir(tmp_path)
    result = pneucosim.run(paper_raw, set={"controller.delta": 30})
    assert list(tmp_path.iterdir()) == [] and result.out_dir is None
    assert result.trace.dtype.names == ("time", "plant.y", "plant.v", "controller.u", "controller.e",
                                        "controller.S", "controller.ym")
    assert len(result.trace) == 2001 and result.trace["time"][-1] == 2.0
    assert result.metrics["steps"] == 2000 and result.metrics["chattering"] is False


def test_run_with_out_writes_what_the_cli_writes_and_the_same_trace(tmp_path, paper_raw):
    memory = pneucosim.run(paper_raw, set=SHORT, plot=False)
    folder = pneucosim.run(paper_raw, set=SHORT, out=tmp_path / "api")
    assert RUN_FILES <= {p.name for p in (tmp_path / "api").iterdir()} and folder.out_dir == tmp_path / "api"
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump(paper_raw))
    assert main(["run", str(path), "--out", str(tmp_path / "cli"), "--quiet", "--set", "master.stop_time=1",
                 "--set", "metrics.transient=0.5"]) == 0
    names, data = read_trace(tmp_path / "cli" / "trace.csv")
    for i, name in enumerate(names):  # memory, the API's folder and the CLI's folder hold one trace
        assert np.array_equal(memory.trace[name], data[:, i]) and np.array_equal(folder.trace[name], data[:, i])
    cli_metrics = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    for key, value in memory.metrics.items():
        assert key == "wall_time_s" or cli_metrics[key] == value, key


def test_an_existing_folder_is_refused_and_overwrite_replaces_it_whole(tmp_path, paper_raw):
    out = tmp_path / "out"
    pneucosim.run(paper_raw, set=SHORT, out=out, plot=False)
    (out / "stale.txt").write_text("from an older run")
    with pytest.raises(ScenarioError, match="exists already; pass overwrite=True"):
        pneucosim.run(paper_raw, set=SHORT, out=out, plot=False)
    assert (out / "stale.txt").exists()  # refused: nothing touched
    pneucosim.run(paper_raw, set=SHORT, out=out, plot=False, overwrite=True)
    assert not (out / "stale.txt").exists() and not (out / "figure.png").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folder left behind


def test_a_failed_run_keeps_its_partial_results_in_place(tmp_path, paper_raw):
    out = tmp_path / "out"
    with pytest.raises(SimulationError):
        pneucosim.run(paper_raw, set={**SHORT, "controller.delta": 0}, out=out, plot=False)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and (out / "trace.csv").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_scenario_arguments_are_checked(paper_raw):
    with pytest.raises(ScenarioError, match="expected a path, a mapping or a Scenario, got int"):
        pneucosim.load(3)
    with pytest.raises(ScenarioError, match="'nosuch' is neither a section"):
        pneucosim.run(paper_raw, set={"nosuch.x": 1})
    s = pneucosim.load(paper_raw, set={"master.step": 5e-4})
    assert pneucosim.load(s).master.step == 5e-4 and pneucosim.load(s, set={"master.step": 1e-3}).master.step == 1e-3
    with pytest.raises(AttributeError, match="no attribute 'nosuch'"):
        pneucosim.nosuch  # noqa: B018


def test_sweep_without_out_returns_rows_and_writes_nothing(tmp_path, monkeypatch):
    sweep_file = tmp_path / "tiny.yaml"
    sweep_file.write_text(yamlio.dump({"base": str(SCENARIOS / "quickstart.yaml"),
                                       "set": {"master.stop_time": 0.5, "metrics.transient": 0.25},
                                       "grid": {"controller.delta": [10, 25]}}))
    monkeypatch.chdir(tmp_path)
    done = pneucosim.sweep(sweep_file, workers=1)
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.yaml"] and done.out_dir is None
    assert [r["point"] for r in done.rows] == [{"controller.delta": 10}, {"controller.delta": 25}]
    single = pneucosim.run(SCENARIOS / "quickstart.yaml", trace=False,
                           set={"master.stop_time": 0.5, "metrics.transient": 0.25, "controller.delta": 25})
    assert done.rows[1]["metrics"]["max_abs_error_after_transient"] == \
        single.metrics["max_abs_error_after_transient"]
