"""The rig in the analysis: validate's warning, design's rows and the valves study, against the linear
theory and hand formulas, on the native PneumaticRig."""
import math
import warnings

import pytest

import pneucosim
from pneucosim import api
from pneucosim.analysis.theory import rig as rig_theory
from pneucosim.fmu_src import rig, smc

pytestmark = pytest.mark.integration
STEP = "scenarios/rig_step_baseline.yaml"


def _warnings(**values):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        pneucosim.validate(STEP, set=values)
    return [str(w.message) for w in caught]


def test_validate_warns_when_the_layer_lies_below_the_valves_limit():
    below = _warnings(**{"controller.delta": 2.0})
    assert len(below) == 1 and "below the rig's delta_min" in below[0] and "the valve's limit" in below[0]
    assert not _warnings(**{"controller.delta": 9000.0})


def test_design_gives_the_linear_theory_and_the_static_error_by_hand():
    s = api.load(STEP)
    rows = pneucosim.design(s, [1e-3], algorithms=("gauss-seidel",), margin=1.2)
    row = rows[0]
    th = rig_theory.theory_for(api.load(STEP))
    assert row["status"] == "ok" and row["delta_min"] == th["delta_min"]
    K = th["bK_worst"] * 30.0 / (1000.0 * rig.BASELINE_RIG.kappa)  # b·K with b = 1000·κ/M0, M0 = 30
    c = smc.PAPER_CONTROLLER
    expected = 1.2 * th["delta_min"] * rig.BASELINE_RIG.F_c / (rig.BASELINE_RIG.kappa * K * c.c1)
    assert row["predicted_static_error"] == pytest.approx(expected, rel=1e-12)
    assert 4e-3 < row["T_a"] < 2e-2  # the baseline valve's lag: a few 2ζ/ω = 7.4 ms


def test_the_valves_study_measures_delta_min_beside_the_linear_theory(tmp_path):
    """One valve class, one step and coupling: the measured δ_min within 15 % of the linear loop's, the run
    at 1.1·δ_min does not chatter, and the files hold the row and the crossover."""
    rows = pneucosim.valves([STEP], [1e-3], algorithms=("gauss-seidel",), out=tmp_path / "v", workers=1)
    (row,) = rows
    assert row["status"] == "ok", row["error"]
    assert row["ratio"] == pytest.approx(row["delta_min_observed"] / row["delta_min_theory"])
    assert 0.85 < row["ratio"] < 1.15
    assert row["delta_ideal"] == pytest.approx(row["bK"] * 1e-3 / 2.0)  # the idealised plant: (g·h)_crit = 2
    assert row["delta_min_observed"] > 10 * row["delta_ideal"]  # the valve, not the sampling, sets it at 1 ms
    assert math.isfinite(row["max_abs_error"])
    assert {p.name for p in (tmp_path / "v").iterdir()} >= {"valves.csv", "valves.png", "report.md"}
    assert "Crossover" in (tmp_path / "v" / "report.md").read_text()


def test_the_stiff_reference_of_the_rig_is_the_co_simulations_limit():
    """The continuous loop of the rig (LSODA, rtol 1e-8) against the co-simulation at h = 1e-4 and 1e-5 over
    the first second of the step: the ZOH coupling is first order, and at 1e-5 y is within 1e-3 mm."""
    import numpy as np

    from pneucosim.analysis.studies import reference as ref
    s = api.load(STEP, {"master.stop_time": 1.0})
    solution = ref.solve(s, ref.output_times(s), rtol=1e-8, atol=1e-10)
    gaps = []
    for h in (1e-4, 1e-5):
        trace = pneucosim.run(s, set={"master.step": h}).trace
        gaps.append(float(np.max(np.abs(np.interp(solution.t, trace["time"], trace["plant.y"]) - solution.y))))
    assert gaps[1] < 1e-3 and 0.9 < math.log10(gaps[0] / gaps[1]) < 1.1, gaps


def test_the_analyses_take_a_rig_scenario_from_the_command_line(tmp_path, capsys):
    """design prints its table with the rig's columns, boundary checks a rig scenario as the valves study
    does (both map it onto the rig's loop, not the idealised plant's), and an analysis that knows only the
    idealised plant refuses it in one line that names the rig's own commands."""
    from pneucosim.cli import main
    assert main(["design", STEP, "--steps", "1e-3", "--algorithm", "gauss-seidel"]) == 0
    out = capsys.readouterr().out
    assert "valve T_a [s]" in out and "static |e| [mm]" in out
    th = rig_theory.theory_for(api.load(STEP))
    assert f"{th['delta_min']:.5g}" in out
    from pneucosim.api.core import checked
    assert checked(api.load(STEP), None, analysis=True).scenario.name == api.load(STEP).name
    assert main(["laws", STEP, "--steps", "1e-3", "--out", str(tmp_path / "laws")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "PneumaticCylinder" in err and "docs/rig.md" in err
    assert not (tmp_path / "laws").exists()


def test_the_valves_command_refuses_bad_input_in_one_line_before_it_runs(tmp_path, capsys):
    from pneucosim.cli import main
    taken = tmp_path / "taken"
    taken.mkdir()
    cases = [(["--margin", "0.5"], "margin"), (["--out", str(taken)], "exists already"),
             (["--steps", "-1e-3"], "every step must be > 0")]
    for extra, words in cases:
        args = ["valves", STEP, "--steps", "1e-3", "--workers", "1", "--out", str(tmp_path / "v"), *extra]
        assert main(args) == 2, extra
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, (extra, err)
        assert not (tmp_path / "v").exists()
    assert main(["valves", "scenarios/quickstart.yaml", "--steps", "1e-3", "--out", str(tmp_path / "v")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "PneumaticRig" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_a_rig_whose_layer_loop_has_no_stable_gain_is_said_in_words():
    """A valve so slow (1 Hz) that the linear rig loop is unstable at every layer gain: validate warns in one
    line, design fails that row with the same words, neither raises (the fuzzer found the traceback)."""
    slow = {"plant.f_v": 1.0}
    warned = _warnings(**slow)
    assert len(warned) == 1 and "no boundary layer stops its limit cycle" in warned[0] and "\n" not in warned[0]
    rows = pneucosim.design(STEP, [1e-3], algorithms=("gauss-seidel",), set=slow)
    assert [r["status"] for r in rows] == ["failed"] and "no boundary layer stops" in rows[0]["error"]
    overflow = _warnings(**{"controller.c1": 1e308})  # the linearisation leaves the floats
    assert len(overflow) == 1 and "not finite" in overflow[0] and "\n" not in overflow[0]
