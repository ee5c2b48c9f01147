"""The boundary study, its report, and the boundary / reference / convergence commands."""
import csv
import math

import pytest

from pneucosim.analysis.studies import report, study
from pneucosim.cli import main
from pneucosim.errors import ScenarioError

from support.paths import SCENARIOS


def test_parse_steps():
    assert study.parse_steps("1e-6:1e-3:4") == pytest.approx([1e-6, 1e-5, 1e-4, 1e-3], rel=1e-12)
    assert study.parse_steps("1e-5,2e-4") == [1e-5, 2e-4]
    for bad in ("1e-3:x:3", "0,1e-3", "", "a"):
        with pytest.raises(ScenarioError, match="--steps"):
            study.parse_steps(bad)


def test_slope_by_hand():
    from pneucosim.analysis.theory.numerics import fit_order
    assert fit_order([1e-4, 1e-3, 1e-2], [3e-2, 3e-1, 3.0]) == pytest.approx(1.0)
    assert fit_order([1.0, 4.0], [1.0, 2.0]) == pytest.approx(0.5)
    assert fit_order([1.0, 2.0, 4.0], [1.0, float("nan"), 2.0]) == pytest.approx(0.5)
    assert math.isnan(fit_order([1.0], [1.0]))


def _row(h, algorithm, observed, frozen):
    return {"h": h, "algorithm": algorithm, "delta_min_observed": observed, "delta_lo": observed * 0.99,
            "delta_hi": observed * 1.01, "delta_min_theory": frozen, "delta_min_model": observed,
            "ratio": observed / frozen, "ratio_model": 1.0, "best_max_abs_error": h, "best_rms_error": h / 2,
            "runs": 8, "wall_time_s": 1.0}


def test_report_states_slopes_and_the_delay_ratio(tmp_path):
    rows = [_row(h, "gauss-seidel", 6e3 * h, 6.9e3 * h) for h in (1e-4, 1e-3)] + \
           [_row(h, "jacobi", 1.2e4 * h, 1.37e4 * h) for h in (1e-4, 1e-3)]
    text = report.write(rows, tmp_path / "report.md", "synthetic", 3.0).read_text()
    assert "| 0.0001 | 2.000 | 1.986 | 2.000 |" in text  # jacobi / gauss-seidel, observed and theories
    assert "| gauss-seidel | 1.000 | 1.000 | 1.000 |" in text


@pytest.mark.integration
def test_boundary_command_writes_csv_png_report(tmp_path, capsys):
    out = tmp_path / "b"
    code = main(["boundary", str(SCENARIOS / "boundary_paper.yaml"), "--steps", "1e-3",
                 "--algorithm", "gauss-seidel", "--out", str(out), "--quiet", "--workers", "1"])
    assert code == 0
    assert {"boundary.csv", "boundary.png", "report.md"} <= {p.name for p in out.iterdir()}
    (row,) = list(csv.DictReader(open(out / "boundary.csv")))
    assert list(row) == list(study.COLUMNS)
    observed, model = float(row["delta_min_observed"]), float(row["delta_min_model"])
    assert abs(observed / model - 1) < 0.10  # the study's acceptance: within 10 % of the theory
    assert float(row["delta_lo"]) < observed < float(row["delta_hi"]) <= 1.02 * float(row["delta_lo"])


def test_boundary_bad_steps_exit_2(capsys):
    assert main(["boundary", str(SCENARIOS / "boundary_paper.yaml"), "--steps", "fast"]) == 2
    assert "--steps fast" in capsys.readouterr().err


@pytest.mark.integration
def test_reference_and_convergence_commands(tmp_path, capsys):
    q = str(SCENARIOS / "quickstart.yaml")
    assert main(["reference", q, "--out", str(tmp_path / "r"), "--set", "master.stop_time=2",
                 "--set", "metrics.transient=1"]) == 0
    assert {"trace.csv", "figure.png", "scenario.resolved.yaml"} <= {p.name for p in (tmp_path / "r").iterdir()}
    assert "reference solved on 201 points" in capsys.readouterr().out
    assert main(["convergence", q, "--steps", "2e-3,1e-3,5e-4", "--out", str(tmp_path / "c"),
                 "--set", "master.stop_time=1", "--set", "metrics.transient=0.5",
                 "--set", "controller.delta=200"]) == 0
    printed = capsys.readouterr().out
    order = float(printed.split("fitted order ")[1].split()[0])
    assert 0.85 <= order <= 1.15
    assert (tmp_path / "c" / "convergence.png").exists()


@pytest.mark.integration
def test_convergence_steps_that_do_not_divide_exit_2(capsys):
    code = main(["convergence", str(SCENARIOS / "quickstart.yaml"), "--steps", "3e-3,2e-3",
                 "--set", "master.stop_time=1", "--set", "metrics.transient=0.5"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not a multiple of h = 0.002" in err[0]


@pytest.mark.integration
def test_reference_refuses_the_sign_law_with_one_line(tmp_path, capsys):
    assert main(["reference", str(SCENARIOS / "paper_fig3_sign.yaml"), "--out", str(tmp_path / "r")]) == 2
    assert "sign law (Theorem 3.1) has no classical continuous solution" in capsys.readouterr().err


def test_parse_dead_times_in_seconds_and_multiples_of_h():
    from pneucosim.analysis.studies.deadtime_report import parse_dead_times
    assert parse_dead_times("0,0.25h,1e-5,2h")(1e-4) == pytest.approx([0.0, 2.5e-5, 1e-5, 2e-4], rel=1e-12)
    for bad in ("a", "0,-1", "inf", "1hh"):
        with pytest.raises(ScenarioError, match="--dead-times"):
            parse_dead_times(bad)


def test_report_gives_the_dead_time_ratio(tmp_path):
    rows = [{**_row(1e-3, "gauss-seidel", 6.0, 6.9), "dead_time": 0.0},
            {**_row(1e-3, "gauss-seidel", 3.0, 3.45), "dead_time": 2.5e-4}]
    text = report.write(rows, tmp_path / "report.md", "synthetic", 3.0).read_text()
    assert "| 0.001 | gauss-seidel | 0.25 | 0.500 | 0.500 | 0.500 |" in text


@pytest.mark.integration
def test_boundary_with_dead_times_halves_delta_min_at_a_quarter_step(tmp_path):
    """τ = h/4: the frozen theory's (g·h)_crit doubles to 4 (docs/theory.md §10); observed within 10 %."""
    out = tmp_path / "b"
    assert main(["boundary", str(SCENARIOS / "boundary_paper.yaml"), "--steps", "1e-3", "--algorithm",
                 "gauss-seidel", "--dead-times", "0,0.25h", "--out", str(out), "--quiet", "--workers", "1"]) == 0
    rows = list(csv.DictReader(open(out / "boundary.csv")))
    assert [float(r["dead_time"]) for r in rows] == [0.0, 2.5e-4]
    assert float(rows[1]["delta_min_observed"]) / float(rows[0]["delta_min_observed"]) == pytest.approx(0.5, rel=0.1)
    assert (out / "deadtime.png").exists()
