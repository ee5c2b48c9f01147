"""The command line: files written, exit codes, one-line errors."""
import json
import subprocess
import sys

import pytest

from pneucosim.cli import main
from pneucosim.config import yamlio
from pneucosim.cosim.recorder import read_trace
from pneucosim.builtin import build as fmus

from support.paths import SCENARIOS

pytestmark = pytest.mark.integration
RUN_FILES = {"trace.csv", "events.csv", "metrics.json", "scenario.resolved.yaml", "manifest.json", "figure.png"}


@pytest.fixture
def scenario_file(tmp_path, paper_raw):
    paper_raw["events"] = [{"time": 1.0, "set": {"plant.M0": 60.0}}]
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump(paper_raw))
    return path


def _one_line_error(capsys, fragment):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0] and "Traceback" not in err[0], err
    return err[0]


def test_run_writes_the_results_folder(scenario_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(scenario_file), "--out", str(out), "--quiet"]) == 0
    assert RUN_FILES <= {p.name for p in out.iterdir()}
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("max_abs_error", "max_abs_error_after_transient", "rms_error_after_transient", "tv_u_per_s",
                "s_sign_change_rate", "max_abs_S_over_delta", "chattering", "steps", "wall_time_s"):
        assert key in metrics
    assert metrics["steps"] == 2000 and metrics["chattering"] is False
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "ok" and manifest["end_time"] == 2.0 and manifest["steps_done"] == 2000
    assert manifest["output_interval"] == pytest.approx(1e-3)
    assert set(manifest["fmus"]) == {"plant", "controller"} and manifest["versions"]["fmpy"]
    names, data = read_trace(out / "trace.csv")
    assert names[0] == "time" and data.shape[0] == 2001
    events = (out / "events.csv").read_text().splitlines()
    assert events[0] == "requested_time,applied_time,step,target,value" and ",1000,plant.M0," in events[1]
    resolved = yamlio.load(out / "scenario.resolved.yaml")
    assert resolved["master"]["order"] == ["controller", "plant"]
    assert capsys.readouterr().out == ""


def test_run_summary_and_overrides(scenario_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(scenario_file), "--out", str(out), "--no-plot", "--set", "controller.delta=30"]) == 0
    assert "max_abs_error_after_transient" in capsys.readouterr().out
    assert not (out / "figure.png").exists()
    assert yamlio.load(out / "scenario.resolved.yaml")["fmus"]["controller"]["parameters"]["delta"] == 30


def test_unknown_key_exits_2_with_one_line(tmp_path, paper_raw, capsys):
    paper_raw["master"]["stepsize"] = 1e-3
    path = tmp_path / "bad.yaml"
    path.write_text(yamlio.dump(paper_raw))
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "master.stepsize: unknown key")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("override,fragment", [
    ("fmus.plant.fmu=nowhere/plant.fmu", "no such file"),
    ("master.step=1e-3x", "master.step: expected a number"),
    ("controller.law=bang", "expected one of: sat, sign"),
])
def test_bad_input_exits_2(scenario_file, tmp_path, capsys, override, fragment):
    assert main(["run", str(scenario_file), "--out", str(tmp_path / "o"), "--set", override]) == 2
    _one_line_error(capsys, fragment)


def test_fmu_error_exits_1_and_keeps_the_partial_trace(scenario_file, tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["run", str(scenario_file), "--out", str(out), "--quiet",
                 "--set", "events=[{time: 0.5, set: {controller.delta: 0}}]"])
    assert code == 1
    line = _one_line_error(capsys, "controller: fmi2DoStep failed")
    assert "t=0.5" in line and "delta must be > 0" in line
    names, data = read_trace(out / "trace.csv")
    assert data[-1, 0] == pytest.approx(0.5)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "delta must be > 0" in manifest["error"]
    assert manifest["steps_done"] == 500


def test_divergence_exits_1(scenario_file, tmp_path, capsys):
    code = main(["run", str(scenario_file), "--out", str(tmp_path / "o"), "--quiet",
                 "--set", "plant.gain=-500"])
    assert code == 1
    _one_line_error(capsys, "diverged")


def test_validate_and_build(scenario_file, tmp_path, capsys):
    assert main(["validate", str(scenario_file)]) == 0
    assert "ok (2 instances, 3 connections, 1 event, order controller -> plant)" in capsys.readouterr().out
    assert main(["build", "--out", str(tmp_path / "fmus"), "--quiet"]) == 0
    assert {p.name for p in (tmp_path / "fmus").glob("*.fmu")} == {f"{n}.fmu" for n in fmus.BUILTIN}


def test_console_script_runs_the_quickstart(tmp_path):
    """The README's main command, end to end in a subprocess (shortened)."""
    proc = subprocess.run([sys.executable, "-m", "pneucosim.cli", "run", str(SCENARIOS / "quickstart.yaml"),
                           "--out", str(tmp_path / "q"), "--set", "master.stop_time=5"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "quickstart: 5000 steps" in proc.stdout and (tmp_path / "q" / "figure.png").exists()


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """`pneucosim schema scenario | head -c 10`: no traceback and no error line, exit 141 (SIGPIPE's)."""
    proc = subprocess.Popen([sys.executable, "-m", "pneucosim", "schema", "scenario"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()  # before the first write
    assert proc.wait(timeout=60) == 141
    assert proc.stderr.read() == b""
