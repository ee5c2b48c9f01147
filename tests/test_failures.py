"""Studies and sweeps whose pairs, rows, steps or points fail (issue 17): the results are written, the
command exits 1 with one line counting the failures, each failure is worded for the user (no Python
class names; a window too short for the chattering rule says so with its numbers), and the Python
API's results list what failed."""
import csv
import math
import re

import pytest

import pneucosim
from support.paths import SCENARIOS
from pneucosim.analysis.theory import failures
from pneucosim.cli import main
from pneucosim.errors import FMUError, ScenarioError, describe

QUICK = str(SCENARIOS / "quickstart.yaml")
# 0.05 s with the window from 0.035 s: at h = 0.01 it holds t = 0.04 and 0.05 (2 steps), at h = 0.1 the
# single, shorter step ending at 0.05 (1 step); the chattering rule needs 16 (metrics.BURST_STEPS)
SHORT = ["--set", "master.stop_time=0.05", "--set", "metrics.transient=0.035"]
CLASS_NAME = re.compile(r"\b[A-Z]\w*(Error|Exception):")


def _one_line(capsys):
    captured = capsys.readouterr()
    progress = re.compile(r"\d+%\|")  # tqdm's bar (stderr, without --quiet)
    lines = [line for line in re.split(r"[\r\n]", captured.err)
             if line.strip() and not line.startswith("pneucosim: warning:") and not progress.search(line)]
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    return lines[0], captured.out


def test_window_steps_by_hand():
    assert failures.window_steps(0.0, 0.05, 0.035, 0.01) == 2
    assert failures.window_steps(0.0, 0.05, 0.035, 0.1) == 1
    assert failures.window_steps(2.0, 2.6, 0.1, 1e-3) == 501  # t = 2.1 .. 2.6
    assert failures.window_steps(0.0, 1.0, 2.0, 0.1) == 0
    assert failures.short_window(16, 0.0, 1e-3) == failures.short_window(27, 2.0, 1e-3) == ""
    assert "holds 26 steps of h = 0.001 s and the chattering rule needs 27" in failures.short_window(26, 2.0, 1e-3)


def test_describe_leaves_out_python_class_names():
    fmu = FMUError("plant", "fmi2DoStep", 0.3, "discard", ["ValueError: max_step must be > 0, got -1.0"])
    assert describe(fmu) == "plant: fmi2DoStep failed with status discard at t=0.3: max_step must be > 0, got -1.0"
    assert describe(ZeroDivisionError("float division by zero")) == "unexpected error: float division by zero"
    assert describe(KeyError()) == "unexpected error without a message"
    assert describe(ScenarioError("a\n  b")) == "a b"


@pytest.mark.integration
def test_a_boundary_study_whose_pairs_all_failed_exits_1_and_says_why(tmp_path, capsys):
    out = tmp_path / "b"
    code = main(["boundary", QUICK, "--steps", "1e-2,1e-1", "--algorithm", "gauss-seidel", "--out", str(out),
                 "--workers", "1", *SHORT])
    line, printed = _one_line(capsys)
    assert code == 1 and line == f"pneucosim: 2 of 2 pairs failed; see {out / 'report.md'}"
    report = (out / "report.md").read_text()
    assert printed.strip() == report.strip()  # the report is still printed and written
    rows = list(csv.DictReader(open(out / "boundary.csv")))
    assert [r["status"] for r in rows] == ["failed", "failed"]
    for r, steps in zip(rows, ("2 steps of h = 0.01 s", "1 step of h = 0.1 s")):
        assert f"the window after the transient holds {steps} and the chattering rule needs 16" in r["error"]
        assert not CLASS_NAME.search(r["error"]) and r["error"] in report
    result = pneucosim.boundary(QUICK, [1e-2, 1e-1], algorithms=["gauss-seidel"], workers=1,
                                set={"master.stop_time": 0.05, "metrics.transient": 0.035})
    assert [r["error"] for r in result.failed] == [r["error"] for r in rows]


@pytest.mark.integration
def test_a_design_whose_rows_fail_lists_them_and_exits_1(capsys):
    code = main(["design", QUICK, "--steps", "1e-2,1e-1", "--algorithm", "gauss-seidel", *SHORT])
    line, printed = _one_line(capsys)
    failed = [row for row in printed.splitlines() if row.startswith("failed:")]
    assert code == 1 and line == f"pneucosim: {len(failed)} of 2 rows failed; listed above"
    assert failed[-1].startswith("failed: h = 0.1, gauss-seidel, tau/h = 0: no chattering even at delta=")
    assert "holds 1 step of h = 0.1 s and the chattering rule needs 16" in failed[-1]
    rows = pneucosim.design(QUICK, [1e-2, 1e-1], algorithms=["gauss-seidel"],
                            set={"master.stop_time": 0.05, "metrics.transient": 0.035})
    assert len(rows) == 2 and [f"failed: h = {r['h']:.3g}, gauss-seidel, tau/h = 0: {r['error']}"
                               for r in rows.failed] == failed
    assert all(r["status"] == "failed" and "delta_min" not in r for r in rows.failed)
    assert main(["design", QUICK, "--steps", "1e-1", "--algorithm", "gauss-seidel", "--quiet", *SHORT]) == 1
    line, _ = _one_line(capsys)
    assert line.startswith("pneucosim: 1 of 1 rows failed; the first: no chattering even at delta=")


@pytest.mark.integration
def test_a_convergence_step_that_fails_is_listed_and_the_order_fitted_over_the_others(tmp_path, capsys):
    """An event at t = 0.9995 s makes the plant's do_step fail; it fires only at h = 5e-4 (at h = 1e-3
    and 2e-3 the first point at or after it is the stop time, where an event is not applied)."""
    out = tmp_path / "c"
    code = main(["convergence", QUICK, "--steps", "2e-3,1e-3,5e-4", "--out", str(out), "--set", "master.stop_time=1",
                 "--set", "metrics.transient=0.5", "--set", "controller.delta=200",
                 "--set", "events=[{time: 0.9995, set: {plant.max_step: -1.0}}]"])
    line, printed = _one_line(capsys)
    assert code == 1 and line == f"pneucosim: 1 of 3 steps failed; see {out / 'convergence.csv'} (status, error)"
    rows = list(csv.DictReader(open(out / "convergence.csv")))
    assert [r["status"] for r in rows] == ["failed", "ok", "ok"] and math.isnan(float(rows[0]["max_abs_y_error"]))
    assert rows[0]["error"] == "plant: fmi2DoStep failed with status discard at t=0.9995: max_step must be > 0, got -1.0"
    (h1, e1), (h2, e2) = [(float(r["h"]), float(r["max_abs_y_error"])) for r in rows[1:]]
    order = math.log(e2 / e1) / math.log(h2 / h1)  # the slope through the two finished steps
    assert float(printed.split("fitted order ")[1].split()[0]) == pytest.approx(order, abs=5e-4)
    assert (out / "convergence.png").exists()


@pytest.mark.integration
def test_a_sweep_with_failed_points_exits_1_with_the_count(tmp_path, capsys):
    """delta 0 makes the controller's do_step fail at two of four points; a diverged point would count
    as a result, not a failure."""
    from pneucosim.config import yamlio
    path = tmp_path / "tiny.yaml"
    path.write_text(yamlio.dump({"base": QUICK, "set": {"master.stop_time": 0.2, "metrics.transient": 0.1},
                                 "grid": {"controller.delta": [0, 25], "master.algorithm": ["gauss-seidel", "jacobi"]}}))
    out = tmp_path / "s"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 1
    line, printed = _one_line(capsys)
    assert line == f"pneucosim: 2 of 4 points failed; see {out / 'sweep.csv'} (status, error)"
    assert "4 points (2 ok, 2 failed, 0 diverged)" in printed
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    bad = [r for r in rows if r["status"] == "failed"]
    assert len(bad) == 2 and all("delta must be > 0" in r["error"] and not CLASS_NAME.search(r["error"]) for r in bad)
    result = pneucosim.sweep(path, workers=1)
    assert sorted(r["error"] for r in result.failed) == sorted(r["error"] for r in bad)


@pytest.mark.integration
def test_a_run_whose_fmu_refuses_a_parameter_says_so_without_class_names(tmp_path, capsys):
    """The FMU's own log says "ValueError: am1 must be > 0, got 0.0"; the line the user reads does not
    name the class (describe)."""
    out = tmp_path / "r"
    code = main(["run", QUICK, "--set", "fmus.controller.parameters.am1=0", "--set", "master.stop_time=0.01",
                 "--set", "metrics.transient=0", "--out", str(out), "--quiet", "--no-plot"])
    assert (code, capsys.readouterr().err) == (1, "pneucosim: failed: controller: fmi2DoStep failed with status discard "
                                                  f"at t=0: am1 must be > 0, got 0.0 (partial results in {out}/)\n")
