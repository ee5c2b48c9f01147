"""The paper's figures as the README and the scenario files state them, co-simulated in full (slow:
`pytest -m slow`, several minutes). Each figure's numbers are checked to the digits the README gives,
and where the theory predicts them (Fig. 4's step limit, Fig. 3's band) against that prediction."""
import pytest

import pneucosim
from support.paths import SCENARIOS
from pneucosim.analysis.theory import band, theory
from pneucosim.config import scenario

pytestmark = [pytest.mark.slow, pytest.mark.integration]


def _run(name, **values):
    return pneucosim.run(SCENARIOS / name, set=values, trace=False, plot=False)


def test_fig3_sign_law_switches_on_nearly_every_step_with_the_error_the_band_predicts():
    result = _run("paper_fig3_sign.yaml")
    m = result.metrics
    assert m["chattering"] and m["s_sign_change_rate"] > 0.9  # README: u switches on nearly every step
    assert m["max_abs_error_after_transient"] == pytest.approx(0.15, abs=0.03)  # README: ≈ 0.15
    s = scenario.read(SCENARIOS / "paper_fig3_sign.yaml")
    samples, window, _ = theory.scenario_samples(s)
    predicted = band.model_band(samples, 1e-4, "gauss-seidel", window)
    assert predicted["max_abs_S"] == pytest.approx(m["max_abs_S"], rel=0.10)


def test_fig4_delta_0005_is_chatter_free_at_5e7_and_chatters_at_1e6():
    s = scenario.read(SCENARIOS / "paper_fig4_boundary.yaml")
    assert theory.theory_for(s)["delta_min"] < 0.005 < theory.theory_for(s, h=1e-6)["delta_min"]
    fine = _run("paper_fig4_boundary.yaml").metrics
    assert not fine["chattering"]
    assert fine["max_abs_error_after_transient"] == pytest.approx(2.8e-6, abs=0.05e-6)  # README: 2.8e-6
    assert _run("paper_fig4_boundary.yaml", **{"master.step": 1e-6}).metrics["chattering"]


@pytest.mark.parametrize("name,max_error", [("paper_fig6_experiment.yaml", 0.004), ("paper_fig7_experiment.yaml", 0.002)])
def test_fig6_fig7_experiments_track_and_switch_the_load_at_3_s(name, max_error):
    result = _run(name)
    m = result.metrics
    assert not m["chattering"]
    assert round(m["max_abs_error"], 3) == max_error  # README: 0.004 / 0.002 mm
    (event,) = result.events
    assert event["requested_time"] == 3.0 and abs(event["applied_time"] - 3.0) < 1e-12
    assert event["step"] == 600_000  # 3 s / 5 µs
