"""Tracking and chattering metrics, accumulated online at every communication step (one sample at a
time, or a block of steps at once in the compiled loop's block mode).

Chattering is a per-step phenomenon, so the metrics see every step, not the decimated trace.
Samples with t >= start + transient form the window "after the transient".

    max_abs_error                  max |e| over the whole run
    max_abs_error_after_transient  max |e| in the window
    rms_error_after_transient      sqrt(mean e²) in the window
    tv_u_per_s                     Σ|u_k − u_(k−1)| over the window, per second
    s_sign_change_rate             fraction of window steps where S changes sign (S_k·S_(k−1) < 0)
    max_abs_S_over_delta           max |S|/δ in the window
    max_abs_S                      max |S| in the window (the sign law's quasi-sliding band, docs/theory.md §11)
    s_burst_sign_changes           most sign changes of S within any burst_steps(D) consecutive window steps
    s_burst_undamped               the same, counted only in windows that hold an undamped sign change (below)
    s_cycle_changes                the longest run of consecutive sign changes of a sustained cycle (below)
    chattering                     see CHATTERING_RULE

A decaying ring is not chattering. A sign change j ends a half-cycle of S (the samples of one sign since
change j − 1); it is *undamped* when the three half-cycles up to it are short (change j − 3 lies within
the burst window before change j: they belong to one oscillation, not to the slow S between zero
crossings) and its peak |S| is at least RING_DECAY = 1/2 of the peak of the half-cycle of the same sign
before it, one period earlier. A ring that a kick sets off (the friction's jump at a velocity reversal,
under the sampling-aware laws) shrinks by more than half per period after its first peak and has no
undamped change; an unstable or marginal sampled loop keeps or grows its amplitude and has. Comparing
half-cycles of the same sign keeps an offset S_eq (which makes consecutive half-cycles unequal) out of the
comparison. A burst of BURST_CHANGES changes within the window always holds one change that can be
tested, its last.

A sustained cycle of any period is chattering too. The burst rule sees the sampled layer loop's own
oscillation, a few steps long; a loop whose actuator lags (the rig's valves) oscillates instead with a
period of tens of milliseconds, thousands of steps, and inside the layer (the valves saturate long
before the command does). A sign change belongs to a sustained cycle when it is undamped by the
same-sign comparison above (without the window), the half-cycle it ends lasts at most CYCLE_HALF_MAX
= 0.25 s (a period of up to half a second: an actuator's limit cycle, not the zero crossings of a
slowly varying equivalent control, which follow the reference) and within CYCLE_REGULARITY of the
half-cycle's before it. CYCLE_CHANGES = 6 such changes in a row (three periods that keep their
amplitude and their period) are a limit cycle. A decaying ring shrinks, and an S that crosses zero at
irregular intervals has no period.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..errors import DivergenceError
from ..config import scenario
from .observer import Observer

BURST_STEPS = 16
BURST_CHANGES = 4
RING_DECAY = 0.5
CYCLE_CHANGES = 6
CYCLE_REGULARITY = 3.0
CYCLE_HALF_MAX = 0.25  # s
CHATTERING_RULE = (f"chattering = s_burst_undamped >= {BURST_CHANGES} or s_cycle_changes >= {CYCLE_CHANGES}: "
                   f"after the transient, S changes "
                   f"sign at least {BURST_CHANGES} times within some {BURST_STEPS} consecutive steps "
                   f"(ceil({BURST_STEPS}·(2D + 1)/3) steps with a feedback delay of D > 1 steps), and one of "
                   f"those changes is undamped: it ends a half-cycle whose peak |S| is at least {RING_DECAY:g} "
                   f"of the same-sign half-cycle's before it (a decaying ring is not chattering); or a sustained "
                   f"cycle of a period from 2 steps to {2 * CYCLE_HALF_MAX:g} s: {CYCLE_CHANGES} sign changes in "
                   f"a row, each undamped, each ending a half-cycle of at most {CYCLE_HALF_MAX:g} s that lasts "
                   f"within {CYCLE_REGULARITY:g}x of the one before it")


def burst_steps(delay_steps: float = 0.0) -> int:
    """The burst window for a feedback delay of D steps (the coupling's 0 or 1 plus dead time / h).

    The layer loop's unstable mode at its limit has a period of 2·(2D + 1) steps (2 without delay, 6
    with one step, 14 with three; docs/theory.md §10). BURST_STEPS = 16 holds 4 sign changes of it up to
    D = 1; beyond, the window grows with the period, so that it holds the same ~5 changes.
    """
    if delay_steps <= 1.0 + 1e-9:
        return BURST_STEPS
    return math.ceil(BURST_STEPS * (2.0 * delay_steps + 1.0) / 3.0 - 1e-9)


def chattering(s_burst_sign_changes: int, s_cycle_changes: int = 0) -> bool:
    """The one chattering rule, shared by metrics.json and the boundary search.

    Chattering is the sampled layer loop's own oscillation: past its limit it alternates S every step
    (no delay) or with a period of about 6 steps (one step of delay), so it shows as a burst of sign
    changes. A smooth S changes sign once per zero crossing, far fewer than BURST_CHANGES in BURST_STEPS
    steps. The rule asks whether such a burst occurs, not for how long: the instability of the layer
    lasts only while M(y) is near its minimum, a few percent of the run near the limit, so a duty-cycle
    rule (the former "rate > 5 %") flagged it only well below the limit (docs/theory.md).
    A loop whose actuator lags instead keeps a slow limit cycle (tens of milliseconds): s_cycle_changes
    counts its sign changes (the module docstring), and CYCLE_CHANGES of them are chattering too.
    """
    return bool(s_burst_sign_changes >= BURST_CHANGES or s_cycle_changes >= CYCLE_CHANGES)


def burst_sign_changes(S, burst_window: int = BURST_STEPS) -> int:
    """s_burst_sign_changes of a whole window of samples at once (numpy array), as OnlineMetrics counts it."""
    S = np.asarray(S, dtype=float)
    flips = np.nonzero(S[1:] * S[:-1] < 0.0)[0] + 1  # pair index of each sign change
    if not len(flips):
        return 0
    counts = np.arange(1, len(flips) + 1) - np.searchsorted(flips, flips - burst_window, side="right")
    return int(counts.max())


class OnlineMetrics:
    """Accumulates the metrics one sample at a time; O(1) memory.

    ring_decay: the RING_DECAY of the rule (the MetricsObserver's); None counts every sign change as
    undamped, so that chattering is the plain burst count (s_burst_undamped = s_burst_sign_changes, and
    no sustained cycle is looked for: s_cycle_changes = 0).
    """

    def __init__(self, window_start: float, burst_window: int = BURST_STEPS, ring_decay: float | None = None):
        self.window_start = window_start
        self.burst_window = burst_window
        self.ring_decay = ring_decay
        self.peak = 0.0  # peak |S| of the current half-cycle
        self.peaks = (math.nan, math.nan)  # of the two half-cycles before it (nan: none)
        self.recent_undamped = deque()  # beside recent: whether each of those changes is undamped
        self.last3 = (-math.inf,) * 3  # the window pairs of the last three sign changes, oldest first
        self.undamped = 0
        self.max_abs_error = 0.0
        self.max_abs_error_after = 0.0
        self.sum_e2 = 0.0
        self.count = 0
        self.pairs = 0
        self.sign_changes = 0
        self.tv_u = 0.0
        self.max_s_over_delta = 0.0
        self.max_abs_S = 0.0
        self.t_first = self.t_last = None
        self.prev = None  # (u, S) of the previous window sample
        self.recent = deque()  # window-pair indices of the sign changes in the last BURST_STEPS pairs
        self.burst = 0
        self.last_change = -math.inf  # time of the last sign change
        self.last_len = math.nan  # duration [s] of the half-cycle before the current one (nan: none)
        self.cycle_run = 0  # sign changes in a row that belong to a sustained cycle, up to the last one
        self.cycle = 0  # the longest such run (s_cycle_changes)

    def update(self, t, e, u, S, delta):
        if not (abs(e) < math.inf and abs(u) < math.inf and abs(S) < math.inf):
            raise DivergenceError(f"diverged at t={t:.9g}: e={e}, u={u}, S={S}")
        self.max_abs_error = max(self.max_abs_error, abs(e))
        if t < self.window_start:
            return
        if self.t_first is None:
            self.t_first = t
        self.t_last = t
        self.count += 1
        self.sum_e2 += e * e
        self.max_abs_error_after = max(self.max_abs_error_after, abs(e))
        self.max_s_over_delta = max(self.max_s_over_delta, abs(S) / delta)
        self.max_abs_S = max(self.max_abs_S, abs(S))
        if self.prev is not None:
            u0, S0 = self.prev
            self.pairs += 1
            self.tv_u += abs(u - u0)
            if S * S0 < 0.0:
                self.sign_changes += 1
                self._cycle(t)
                self._change(self.pairs, abs(S))
            else:
                self.peak = max(self.peak, abs(S))
        else:
            self.peak = abs(S)
        self.prev = (u, S)

    def _cycle(self, t):
        """Whether the sign change at `pair` continues a sustained cycle (the module docstring); before
        _change, which moves the half-cycle peaks on."""
        if self.ring_decay is None:
            return
        length = t - self.last_change
        undamped = bool(self.peak >= self.ring_decay * self.peaks[0])
        regular = length <= CYCLE_REGULARITY * self.last_len and self.last_len <= CYCLE_REGULARITY * length
        self.cycle_run = self.cycle_run + 1 if undamped and length <= CYCLE_HALF_MAX and regular else 0
        self.cycle = max(self.cycle, self.cycle_run)
        self.last_change, self.last_len = t, length

    def _change(self, pair, new_peak):
        """A sign change at window pair `pair`: the half-cycle that ends, the burst windows."""
        undamped = self.ring_decay is None or (pair - self.last3[0] < self.burst_window
                                               and bool(self.peak >= self.ring_decay * self.peaks[0]))
        self.peaks, self.peak = (self.peaks[1], self.peak), new_peak
        self.last3 = (*self.last3[1:], pair)
        self.recent.append(pair)
        self.recent_undamped.append(undamped)
        while self.recent[0] <= pair - self.burst_window:
            self.recent.popleft()
            self.recent_undamped.popleft()
        self.burst = max(self.burst, len(self.recent))
        if any(self.recent_undamped):
            self.undamped = max(self.undamped, len(self.recent))


    def update_block(self, t, e, u, S, delta):
        """update() for each sample of numpy arrays in turn (times increasing), in a few array operations;
        the same values but for the rounding of the two sums (rms and tv_u, summed pairwise)."""
        finite = np.isfinite(e) & np.isfinite(u) & np.isfinite(S)
        if not finite.all():
            i = int(np.argmin(finite))
            self.update_block(t[:i], e[:i], u[:i], S[:i], delta[:i])
            self.update(float(t[i]), float(e[i]), float(u[i]), float(S[i]), float(delta[i]))  # raises
        if not len(t):
            return
        self.max_abs_error = max(self.max_abs_error, float(np.max(np.abs(e))))
        w = int(np.searchsorted(t, self.window_start, side="left"))  # the first sample with t >= window_start
        if w == len(t):
            return
        t, e, u, S, delta = t[w:], e[w:], u[w:], S[w:], delta[w:]
        if self.t_first is None:
            self.t_first = float(t[0])
        self.t_last = float(t[-1])
        self.count += len(t)
        self.sum_e2 += float(np.dot(e, e))
        self.max_abs_error_after = max(self.max_abs_error_after, float(np.max(np.abs(e))))
        self.max_s_over_delta = max(self.max_s_over_delta, float(np.max(np.abs(S) / delta)))
        self.max_abs_S = max(self.max_abs_S, float(np.max(np.abs(S))))
        shift = 0 if self.prev is None else 1  # S[i] is the sample at t[i - shift]
        if self.prev is not None:
            u, S = np.concatenate(([self.prev[0]], u)), np.concatenate(([self.prev[1]], S))
        first = self.pairs + 1  # the number of the block's first pair (u[0], u[1])
        self.pairs += len(u) - 1
        self.tv_u += float(np.sum(np.abs(np.diff(u))))
        at = np.nonzero(S[1:] * S[:-1] < 0.0)[0] + 1  # sample index (in S) of each sign change
        flips = at - 1 + first  # the pair numbers of the sign changes
        segments = np.maximum.reduceat(np.abs(S), np.concatenate(([0], at)))  # peak of each half-cycle piece
        ended = np.concatenate(([max(self.peak, float(segments[0]))], segments[1:-1])) if len(at) else np.zeros(0)
        if len(flips):
            self.sign_changes += len(flips)
            full = np.concatenate((self.peaks, ended))
            pairs = np.concatenate((self.last3, flips))
            if self.ring_decay is not None:
                self._cycle_block(t[at - shift], full)
            short = flips - pairs[:len(flips)] < self.burst_window  # change j − 3 within the window
            undamped = np.ones(len(flips), bool) if self.ring_decay is None else \
                short & (full[2:] >= self.ring_decay * full[:-2])
            self.last3 = tuple(float(x) for x in pairs[-3:])
            known = np.concatenate((np.array(self.recent, dtype=np.int64), flips))
            known_undamped = np.concatenate((np.array(self.recent_undamped, dtype=bool), undamped))
            starts = np.searchsorted(known, flips - self.burst_window, side="right")
            ends = np.arange(len(self.recent), len(known))
            within = ends + 1 - starts  # changes in the window ending at each
            self.burst = max(self.burst, int(within.max()))
            count = np.concatenate(([0], np.cumsum(known_undamped)))
            has = count[ends + 1] - count[starts] > 0
            if has.any():
                self.undamped = max(self.undamped, int(within[has].max()))
            keep = known > self.pairs - self.burst_window
            self.recent, self.recent_undamped = deque(known[keep].tolist()), deque(known_undamped[keep].tolist())
            self.peaks = tuple(float(x) for x in full[-2:])
            self.peak = float(segments[-1])
        else:
            self.peak = max(self.peak, float(segments[-1]))
        self.prev = (float(u[-1]), float(S[-1]))

    def _cycle_block(self, times, full):
        """_cycle for each sign change of a block: times (when they happen), full (the two half-cycle peaks
        before them, then the peak of each half-cycle they end)."""
        length = times - np.concatenate(([self.last_change], times[:-1]))
        before = np.concatenate(([self.last_len], length[:-1]))
        undamped = full[2:] >= self.ring_decay * full[:-2]
        ok = undamped & (length <= CYCLE_HALF_MAX) & (length <= CYCLE_REGULARITY * before) & \
            (before <= CYCLE_REGULARITY * length)
        index = np.arange(len(ok))
        last_break = np.maximum.accumulate(np.where(ok, -1, index))  # the last change that broke the run
        run = np.where(last_break < 0, self.cycle_run + index + 1, index - last_break)
        self.cycle = max(self.cycle, int(run.max()))
        self.cycle_run = int(run[-1])
        self.last_change, self.last_len = float(times[-1]), float(length[-1])

    def result(self) -> dict:
        duration = (self.t_last - self.t_first) if self.count > 1 else 0.0
        rate = self.sign_changes / self.pairs if self.pairs else 0.0
        return {
            "max_abs_error": self.max_abs_error,
            "max_abs_error_after_transient": self.max_abs_error_after,
            "rms_error_after_transient": math.sqrt(self.sum_e2 / self.count) if self.count else 0.0,
            "tv_u_per_s": self.tv_u / duration if duration > 0 else 0.0,
            "s_sign_change_rate": rate,
            "max_abs_S_over_delta": self.max_s_over_delta,
            "max_abs_S": self.max_abs_S,
            "s_burst_sign_changes": self.burst,
            "s_burst_undamped": self.undamped,
            "s_cycle_changes": self.cycle,
            "chattering": chattering(self.undamped, self.cycle),
        }


class MetricsObserver(Observer):
    """Feeds OnlineMetrics from the error, command, surface and boundary signals after every step."""

    def reads(self, plan):
        m = plan.scenario.metrics
        return [m.error, m.command, m.surface, m.boundary]

    def watches(self, plan):
        m = plan.scenario.metrics
        return [m.error, m.command, m.surface]

    def post_init(self, ex, t):
        m = ex.plan.scenario.metrics
        self.online = OnlineMetrics(ex.grid.start + m.transient, burst_steps(feedback_delay(ex.plan)), RING_DECAY)
        self.refs = (m.error, m.command, m.surface, m.boundary)
        self.slots = [ex.buffer(r) for r in self.refs]

    def post_step(self, ex, k, t):
        (e, i), (u, j), (S, m), (d, n) = self.slots
        self.online.update(t, e[i], u[j], S[m], d[n])

    def post_block(self, ex, block):
        self.online.update_block(block.post_times, *(block.values(r) for r in self.refs))

    def result(self) -> dict:
        return self.online.result()


def feedback_delay(plan) -> float:
    """D in steps: 1 for Jacobi (0 Gauss-Seidel) plus every instance's `dead_time` parameter / h."""
    return scenario.feedback_delay(plan.scenario, plan.parameters)
