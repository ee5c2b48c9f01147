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


@settings(max_examples=40, deadline=None)
@given(S=arrays(float, 30, elements=finite), start=st.integers(0, 28), delta=st.floats(1e-3, 10))
def test_max_abs_S_is_the_window_maximum_independent_of_delta(S, start, delta):
    t = np.arange(30) * 0.01
    m = OnlineMetrics(t[start])
    for ti, si in zip(t, S):
        m.update(ti, 0.0, 0.0, si, delta)
    assert m.result()["max_abs_S"] == np.max(np.abs(S[start:]))


def test_burst_window_follows_the_period_of_the_delayed_mode():
    """The limit mode of a loop with D steps of delay has period 2(2D + 1): 14 steps at D = 3."""
    from pneucosim.cosim.metrics import burst_steps
    assert burst_steps(0.0) == burst_steps(1.0) == BURST_STEPS == 16
    assert burst_steps(3.0) == 38 and burst_steps(2.0) == 27
    S = np.cos(2 * np.pi * np.arange(400) / 14 + 0.1)  # one sign change every 7 steps
    results = []
    for window in (BURST_STEPS, burst_steps(3.0)):
        m = OnlineMetrics(0.0, window)
        for k, si in enumerate(S):
            m.update(k * 1e-3, 0.0, 0.0, si, 1.0)
        results.append(m.result()["chattering"])
    assert results == [False, True]


@settings(max_examples=60, deadline=None)
@given(S=arrays(float, 60, elements=st.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0])), window=st.integers(2, 40))
def test_batch_burst_count_equals_the_online_one(S, window):
    from pneucosim.cosim.metrics import burst_sign_changes
    m = OnlineMetrics(0.0, window)
    for k, si in enumerate(S):
        m.update(k * 1e-3, 0.0, 0.0, si, 1.0)
    assert burst_sign_changes(S, window) == m.result()["s_burst_sign_changes"]


@settings(max_examples=80, deadline=None)
@given(S=arrays(float, 60, elements=st.sampled_from([-2.0, -0.5, 0.0, 0.5, 3.0])),
       u=arrays(float, 60, elements=finite), e=arrays(float, 60, elements=finite),
       start=st.integers(0, 59), cuts=st.lists(st.integers(1, 59), max_size=8), window=st.integers(2, 9))
def test_blocks_equal_samples(S, u, e, start, cuts, window):
    """update_block over any split of the samples equals update() sample by sample (the block mode of
    the compiled loop): the burst window is carried across the seams."""
    t = np.arange(60) * 0.01
    delta = np.full(60, 0.5)
    one, blocks = OnlineMetrics(t[start], window), OnlineMetrics(t[start], window)
    for row in zip(t, e, u, S, delta):
        one.update(*row)
    edges = [0, *sorted(set(cuts)), 60]
    for a, b in zip(edges, edges[1:]):
        blocks.update_block(t[a:b], e[a:b], u[a:b], S[a:b], delta[a:b])
    expected, got = one.result(), blocks.result()
    for key in ("rms_error_after_transient", "tv_u_per_s"):
        assert got.pop(key) == pytest.approx(expected.pop(key), rel=1e-12, abs=1e-300)
    assert got == expected


def test_a_non_finite_sample_in_a_block_is_divergence_at_its_time():
    t = np.array([0.1, 0.2, 0.3])
    m = OnlineMetrics(0.0)
    with pytest.raises(DivergenceError, match="diverged at t=0.3"):
        m.update_block(t, np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, math.inf]), np.zeros(3), np.ones(3))
    assert m.max_abs_error == 1.0  # the samples before it were taken
