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


def _ring_aware(S, window=BURST_STEPS):
    from pneucosim.cosim.metrics import RING_DECAY
    m = OnlineMetrics(0.0, window, RING_DECAY)
    for k, si in enumerate(S):
        m.update(k * 1e-3, 0.0, 0.0, float(si), 1.0)
    return m.result()


def test_a_decaying_ring_is_not_chattering_and_a_sustained_or_growing_mode_is():
    """Hand-made: a ring of period 8 steps that loses 70 % per period, a flip mode of constant amplitude on an
    offset (half-cycles alternate in size), a growing delayed mode of period 6; all on a smooth S."""
    k = np.arange(400)
    smooth = 1e-3 + 0 * k
    ring = smooth.copy()
    ring[100:140] += 0.02 * 0.3 ** ((k[100:140] - 100) / 8) * np.cos(2 * np.pi * (k[100:140] - 100) / 8)
    r = _ring_aware(ring)
    assert r["s_burst_sign_changes"] >= BURST_CHANGES and r["s_burst_undamped"] == 0 and not r["chattering"]
    flip = smooth.copy()
    flip[100:120] = 0.4e-3 + 1e-3 * (-1.0) ** k[100:120]  # S_eq offset: |S| alternates 1.4e-3, 0.6e-3
    growing = smooth.copy()
    growing[100:130] = 1e-4 * 1.05 ** (k[100:130] - 100) * np.cos(2 * np.pi * (k[100:130] - 100) / 6 + 0.3)
    for S in (flip, growing):
        r = _ring_aware(S)
        assert r["chattering"] and r["s_burst_undamped"] == r["s_burst_sign_changes"]


@settings(max_examples=80, deadline=None)
@given(S=arrays(float, 60, elements=st.sampled_from([-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 3.0])),
       start=st.integers(0, 59), cuts=st.lists(st.integers(1, 59), max_size=8), window=st.integers(2, 9))
def test_ring_aware_blocks_equal_samples(S, start, cuts, window):
    from pneucosim.cosim.metrics import RING_DECAY
    t = np.arange(60) * 0.01
    zeros, delta = np.zeros(60), np.full(60, 0.5)
    one, blocks = OnlineMetrics(t[start], window, RING_DECAY), OnlineMetrics(t[start], window, RING_DECAY)
    for row in zip(t, zeros, zeros, S, delta):
        one.update(*row)
    edges = [0, *sorted(set(cuts)), 60]
    for a, b in zip(edges, edges[1:]):
        blocks.update_block(t[a:b], zeros[a:b], zeros[a:b], S[a:b], delta[a:b])
    assert blocks.result() == one.result()


@settings(max_examples=80, deadline=None)
@given(S=arrays(float, 50, elements=finite), window=st.integers(2, 20))
def test_ring_aware_count_against_a_direct_computation(S, window):
    """s_burst_undamped from the half-cycles written out directly."""
    from pneucosim.cosim.metrics import RING_DECAY
    flips = [i for i in range(1, 50) if S[i] * S[i - 1] < 0]
    starts = [0] + flips
    peaks = [max(abs(S[a:b])) for a, b in zip(starts, flips)]  # the half-cycle ended by each change
    undamped = [j >= 3 and flips[j] - flips[j - 3] < window and peaks[j] >= RING_DECAY * peaks[j - 2]
                for j in range(len(flips))]
    best = 0
    for f in flips:
        inside = [i for i in range(len(flips)) if f - window < flips[i] <= f]
        if any(undamped[i] for i in inside):
            best = max(best, len(inside))
    assert _ring_aware(S, window)["s_burst_undamped"] == best


def _cycle_metrics(S, h=1e-3):
    from pneucosim.cosim.metrics import RING_DECAY
    m = OnlineMetrics(0.0, BURST_STEPS, RING_DECAY)
    m.update_block(np.arange(len(S)) * h, np.zeros(len(S)), np.zeros(len(S)), np.asarray(S, float),
                   np.full(len(S), 1.0))
    return m.result()


@pytest.mark.parametrize("period", [2, 6, 40, 400])
@pytest.mark.parametrize("amplitude", [2.0, 0.02])
def test_a_sustained_cycle_of_any_period_is_chattering_in_or_out_of_the_layer(period, amplitude):
    """A limit cycle of S, 2 to 400 steps of 1 ms a period, through the layer (2δ) or inside it (0.02δ, the
    rig's valves saturate before the command does): chattering, whatever the burst rule sees."""
    k = np.arange(4 * period + 8)
    r = _cycle_metrics(amplitude * np.sin(2 * np.pi * k / period + np.pi / 4))  # no sample exactly on zero
    assert r["chattering"] and r["s_cycle_changes"] >= 6
    if period >= 40:  # far fewer than BURST_CHANGES changes in BURST_STEPS steps: only the cycle rule sees it
        assert r["s_burst_undamped"] < BURST_CHANGES


def test_a_decaying_ring_an_irregular_S_and_a_forced_slow_S_are_not_chattering():
    """A cycle of 400 steps that keeps 30 % of its amplitude per period; an S whose zero crossings come at
    irregular intervals (half-cycles of 50, 200, 60, 230, ... steps); and an S that follows a reference of a
    4 s period over 20 s (ten regular half-cycles of 2 s: the equivalent control's, not a limit cycle)."""
    k = np.arange(4000)
    ring = 5.0 * 0.3 ** (k / 400) * np.sin(2 * np.pi * k / 400 + 0.1)
    lengths = [50, 200, 60, 230, 40, 190, 45, 240, 55]
    irregular = np.concatenate([(-1.0) ** i * 3.0 * np.sin(np.pi * (np.arange(n) + 0.5) / n)
                                for i, n in enumerate(lengths)])
    forced = 0.3 * np.sin(2 * np.pi * np.arange(20000) * 1e-3 / 4.0 + 0.1)
    for S in (ring, irregular, forced):
        r = _cycle_metrics(S)
        assert r["s_cycle_changes"] < 6 and not r["chattering"]


@settings(max_examples=60, deadline=None)
@given(S=arrays(float, 400, elements=st.sampled_from([-3.0, -1.5, -0.2, 0.3, 1.2, 2.5])),
       cuts=st.lists(st.integers(1, 399), max_size=10), h=st.sampled_from([1e-3, 2e-3]))
def test_cycle_count_against_a_direct_computation(S, cuts, h):
    """s_cycle_changes from the half-cycles written out directly, in samples and in blocks."""
    from pneucosim.cosim.metrics import CYCLE_HALF_MAX, CYCLE_REGULARITY, RING_DECAY
    S = np.repeat(S, 3)[:400]  # half-cycles of 3 steps and more
    flips = [i for i in range(1, len(S)) if S[i] * S[i - 1] < 0]
    starts = [0] + flips
    peaks = [max(abs(S[a:b])) for a, b in zip(starts, flips)]
    t = np.arange(len(S)) * h
    durations = [float(t[b] - t[starts[j]]) if j else math.inf for j, b in enumerate(flips)]
    best = run = 0
    for j in range(len(flips)):
        ok = (j >= 2 and peaks[j] >= RING_DECAY * peaks[j - 2] and durations[j] <= CYCLE_HALF_MAX
              and durations[j] <= CYCLE_REGULARITY * durations[j - 1]
              and durations[j - 1] <= CYCLE_REGULARITY * durations[j])
        run = run + 1 if ok else 0
        best = max(best, run)
    one, blocks = OnlineMetrics(0.0, BURST_STEPS, RING_DECAY), OnlineMetrics(0.0, BURST_STEPS, RING_DECAY)
    for row in zip(t, S):
        one.update(row[0], 0.0, 0.0, float(row[1]), 1.0)
    edges = [0, *sorted(set(cuts)), len(S)]
    for a, b in zip(edges, edges[1:]):
        blocks.update_block(t[a:b], np.zeros(b - a), np.zeros(b - a), S[a:b], np.full(b - a, 1.0))
    assert one.result()["s_cycle_changes"] == best
    assert blocks.result() == one.result()
