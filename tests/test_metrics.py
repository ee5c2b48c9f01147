"""Online metrics against a direct numpy computation over the same samples."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pneucosim.cosim.metrics import BURST_CHANGES, BURST_STEPS, OnlineMetrics
from pneucosim.errors import DivergenceError

finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(e=arrays(float, 40, elements=finite), u=arrays(float, 40, elements=finite),
       S=arrays(float, 40, elements=finite), start=st.integers(0, 38))
def test_online_equals_numpy(e, u, S, start):
    t = np.arange(40) * 0.01
    delta = 0.5
    m = OnlineMetrics(t[start])
    for row in zip(t, e, u, S):
        m.update(*row, delta)
    r = m.result()
    w = slice(start, None)
    assert r["max_abs_error"] == np.max(np.abs(e))
    assert r["max_abs_error_after_transient"] == np.max(np.abs(e[w]))
    assert r["rms_error_after_transient"] == pytest.approx(np.sqrt(np.mean(e[w] ** 2)), rel=1e-12, abs=1e-300)
    duration = t[-1] - t[start]
    assert r["tv_u_per_s"] == pytest.approx(np.sum(np.abs(np.diff(u[w]))) / duration, rel=1e-12)
    rate = np.mean(S[w][1:] * S[w][:-1] < 0)
    assert r["s_sign_change_rate"] == pytest.approx(rate)
    assert r["max_abs_S_over_delta"] == pytest.approx(np.max(np.abs(S[w])) / delta)
    flips = np.nonzero(S[w][1:] * S[w][:-1] < 0)[0]
    burst = max((int(np.sum((flips > f - BURST_STEPS) & (flips <= f))) for f in flips), default=0)
    assert r["s_burst_sign_changes"] == burst
    assert r["chattering"] == (burst >= BURST_CHANGES)


def test_alternating_surface_is_chattering_and_a_smooth_one_is_not():
    t = np.arange(1000) * 1e-3
    for S, expected in ((np.cos(np.pi * np.arange(1000)), True), (np.sin(2 * t), False)):
        m = OnlineMetrics(0.0)
        for ti, si in zip(t, S):
            m.update(ti, 0.0, si, si, 1.0)
        assert m.result()["chattering"] is expected


def test_non_finite_values_are_divergence():
    m = OnlineMetrics(0.0)
    with pytest.raises(DivergenceError, match="diverged at t=0.5"):
        m.update(0.5, math.nan, 0.0, 0.0, 1.0)
