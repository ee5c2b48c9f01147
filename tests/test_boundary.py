"""The observed chattering boundary on the real FMUs, against the theory; the burst rule it uses."""
import math

import numpy as np
import pytest

from pneucosim.analysis.studies import boundary
from pneucosim.analysis.theory import theory
from pneucosim.config import scenario
from pneucosim.cosim.metrics import BURST_CHANGES, BURST_STEPS, OnlineMetrics


def _rule(S, transient=0):
    m = OnlineMetrics(float(transient))
    for k, value in enumerate(S):
        m.update(float(k), 0.0, 0.0, float(value), 1.0)
    return m.result()


def test_burst_rule_sees_short_bursts_of_either_mode_and_not_a_smooth_crossing():
    smooth = np.sin(np.linspace(0, 20, 4000)) + 1e-3  # a few slow crossings
    assert not _rule(smooth)["chattering"]
    for period in (2, 6):  # the no-delay flip and the delayed mode at their limits
        burst = smooth.copy()
        k = np.arange(2 * period + 1)
        burst[1000:1000 + len(k)] = 0.1 * np.cos(2 * np.pi * k / period)
        result = _rule(burst)
        assert result["chattering"] and result["s_sign_change_rate"] < 0.01
    few = smooth.copy()
    few[1000:1000 + BURST_CHANGES] = [(-1) ** i for i in range(BURST_CHANGES)]  # BURST_CHANGES − 1 changes
    assert _rule(few)["s_burst_sign_changes"] == BURST_CHANGES - 1 + (few[999] * few[1000] < 0)
    spread = smooth.copy()
    spread[1000:1000 + 4 * BURST_STEPS:BURST_STEPS] *= -1  # isolated one-sample flips: 2 changes each
    assert not _rule(spread)["chattering"]


@pytest.fixture
def short_run(paper_raw):
    """The paper's case up to one M minimum (descending zero crossing at t ≈ 2.25 s)."""
    for item in ("master.stop_time=3", "metrics.transient=1"):
        paper_raw = scenario.apply_override(paper_raw, item)
    return scenario.parse(paper_raw)


@pytest.mark.integration
@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_observed_boundary_matches_the_time_varying_model(short_run, fmu_dir, h):
    found = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        b = boundary.delta_min_observed(short_run, h, algorithm, fmu_dir=fmu_dir)
        assert b.hi / b.lo <= 1.02 and dict(b.trials)[b.lo] and not dict(b.trials)[b.hi]
        t = theory.theory_for(boundary.with_step(short_run, h, algorithm), model=True)
        assert b.value == pytest.approx(t["delta_min_model"], rel=0.03)
        assert 0.6 * t["delta_min"] < b.value < t["delta_min"]  # finite dwell: below the frozen limit
        found[algorithm] = b.value
    assert 1.75 < found["jacobi"] / found["gauss-seidel"] < 2.0


def test_with_step_changes_only_the_master(short_run):
    s = boundary.with_step(short_run, 1e-4, "jacobi", ["controller.delta=3"])
    assert (s.master.step, s.master.algorithm) == (1e-4, "jacobi")
    assert dict(s.instance("controller").parameters)["delta"] == 3
    assert s.output == short_run.output and math.isclose(s.metrics.transient, 1.0)
