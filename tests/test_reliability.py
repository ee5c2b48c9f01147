"""The cases the issue found by hand: each is one line on stderr and the documented exit code."""
import json

import pytest

from pneucosim.cli import main

pytestmark = pytest.mark.integration


def _err(capsys):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("text,fragment", [
    ("parameters: -1", "fmus.plant.parameters: expected a mapping, got a number -1"),
    ("\x00", "is not allowed in YAML"),
])
def test_known_bad_files_are_one_line(paper_raw, tmp_path, capsys, text, fragment):
    import yaml
    body = yaml.safe_dump(paper_raw, sort_keys=False)
    body = body.replace("  plant:\n    fmu: PneumaticCylinder\n    parameters: {}",
                        f"  plant:\n    fmu: PneumaticCylinder\n    {text}") if text.startswith("param") else text + body
    path = tmp_path / "s.yaml"
    path.write_text(body)
    assert main(["validate", str(path)]) == 2
    assert fragment in _err(capsys)


def test_boundary_on_a_scenario_too_short_to_chatter_reports_the_failed_pair(paper_raw, tmp_path, capsys):
    """It used to end in `ValueError: delta_min_observed: no chattering even at delta=...` and a traceback;
    now the pair is recorded as failed with its one-line error, in report.md, and (issue 17) the command
    exits 1 with one line counting the failed pairs."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps(paper_raw))
    code = main(["boundary", str(path), "--steps", "1e-3", "--algorithm", "gauss-seidel", "--quiet",
                 "--out", str(tmp_path / "b"), "--set", "master.stop_time=0.003", "--set", "metrics.transient=0"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    lines = [line for line in err.splitlines() if not line.startswith("pneucosim: warning:")]
    assert lines == [f"pneucosim: 1 of 1 pairs failed; see {tmp_path / 'b' / 'report.md'}"], err
    report = (tmp_path / "b" / "report.md").read_text()
    assert "Failed pairs (1" in report and "no chattering even at delta=" in report


def test_a_second_run_is_refused_and_overwrite_replaces_the_folder_whole(paper_raw, tmp_path, capsys):
    """Before, a second `run --no-plot` left the first run's figure.png beside the new trace."""
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**paper_raw, "master": {**paper_raw["master"], "stop_time": 0.6}}))
    out = tmp_path / "o"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert (out / "figure.png").exists()
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plot"]) == 2
    assert "exists already; pass --overwrite" in _err(capsys)
    assert (out / "figure.png").exists()  # untouched
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plot", "--overwrite"]) == 0
    assert not (out / "figure.png").exists() and (out / "trace.csv").exists()
    assert not list(tmp_path.glob(".o.*"))  # no staged or old folder left behind
