"""`pneucosim design`: the model's recommendation against co-simulation, the CLI's JSON and bad input."""
import json

import pytest

import pneucosim
from support.paths import SCENARIOS
from pneucosim.analysis.theory import band, theory
from pneucosim.analysis.studies import boundary
from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.errors import ScenarioError

PAPER = SCENARIOS / "boundary_paper.yaml"


def _metrics(s, **values):
    return pneucosim.run(s, set=values, trace=False, plot=False).metrics


@pytest.mark.integration
@pytest.mark.parametrize("algorithm,tau_over_h", [("gauss-seidel", 0.0), ("gauss-seidel", 0.25), ("jacobi", 0.5)])
def test_recommendation_holds_in_co_simulation_and_the_error_is_predicted(algorithm, tau_over_h):
    h = 1e-3
    (row,) = pneucosim.design(PAPER, [h], algorithms=[algorithm], dead_times=[tau_over_h * h], margin=1.2)
    assert row["delta_recommended"] == pytest.approx(1.2 * row["delta_min"], rel=1e-12)
    s = boundary.with_step(scenario.read(PAPER), h, algorithm, [f"plant.dead_time={tau_over_h * h!r}"])
    above = _metrics(s, **{"controller.delta": row["delta_recommended"]})
    below = _metrics(s, **{"controller.delta": 0.9 * row["delta_min"]})
    assert not above["chattering"] and below["chattering"]
    assert row["predicted_max_abs_error"] == pytest.approx(above["max_abs_error_after_transient"], rel=0.05)


@pytest.mark.integration
def test_sign_law_band_matches_co_simulation_within_10_percent():
    h = 1e-4
    s = boundary.with_step(scenario.read(PAPER, ["controller.law=sign"]), h, "gauss-seidel")
    samples, window, _ = theory.scenario_samples(s, h)
    predicted = band.model_band(samples, h, "gauss-seidel", window)
    measured = _metrics(s)
    assert predicted["max_abs_S"] == pytest.approx(measured["max_abs_S"], rel=0.10)
    assert predicted["max_abs_error"] == pytest.approx(measured["max_abs_error_after_transient"], rel=0.10)
    simple = band.simple_band(samples, h, "gauss-seidel", window)
    assert measured["max_abs_S"] < simple  # the relay's bound holds, loosely


@pytest.mark.integration
def test_design_json_has_the_documented_keys(capsys):
    code = main(["design", str(SCENARIOS / "paper_fig3_sign.yaml"), "--steps", "1e-3", "--algorithm", "jacobi",
                 "--dead-times", "0,0.5h", "--set", "master.stop_time=3", "--set", "metrics.transient=2", "--json"])
    assert code == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["dead_time"] for r in rows] == [0.0, 5e-4]
    for r in rows:
        assert {"h", "algorithm", "dead_time", "delta_min", "delta_recommended", "predicted_max_abs_error",
                "predicted_max_abs_S"} <= set(r)


@pytest.mark.parametrize("args,message", [
    (["--margin", "0.5"], "--margin 0.5: must be a number >= 1"),
    (["--dead-times", "0,x"], "--dead-times 0,x: 'x' is not a number"),
    (["--dead-times=-1h"], "a dead time must be >= 0"),
    (["--steps", "fast"], "--steps fast"),
])
def test_design_bad_input_is_one_line_exit_2(args, message, capsys):
    argv = ["design", str(PAPER), "--steps", "1e-3", *args] if args[0] != "--steps" else ["design", str(PAPER), *args]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_design_api_rejects_an_unknown_algorithm():
    with pytest.raises(ScenarioError, match="algorithms"):
        pneucosim.design(PAPER, [1e-3], algorithms=["euler"])


def test_design_refuses_a_negative_dead_time_from_set_with_one_line(capsys):
    assert main(["design", str(PAPER), "--steps", "1e-3", "--set", "plant.dead_time=-1e-4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dead_time must be a number of seconds >= 0, got -0.0001" in err[0]
