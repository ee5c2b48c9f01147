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
    chattering                     see CHATTERING_RULE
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
CHATTERING_RULE = (f"chattering = s_burst_sign_changes >= {BURST_CHANGES}: after the transient, S changes "
                   f"sign at least {BURST_CHANGES} times within some {BURST_STEPS} consecutive steps "
                   f"(ceil({BURST_STEPS}·(2D + 1)/3) steps with a feedback delay of D > 1 steps)")


def burst_steps(delay_steps: float = 0.0) -> int:
    """The burst window for a feedback delay of D steps (the coupling's 0 or 1 plus dead time / h).

    The layer loop's unstable mode at its limit has a period of 2·(2D + 1) steps (2 without delay, 6
    with one step, 14 with three; docs/theory.md §10). BURST_STEPS = 16 holds 4 sign changes of it up to
    D = 1; beyond, the window grows with the period, so that it holds the same ~5 changes.
    """
    if delay_steps <= 1.0 + 1e-9:
        return BURST_STEPS
    return math.ceil(BURST_STEPS * (2.0 * delay_steps + 1.0) / 3.0 - 1e-9)


def chattering(s_burst_sign_changes: int) -> bool:
    """The one chattering rule, shared by metrics.json and the boundary search.

    Chattering is the sampled layer loop's own oscillation: past its limit it alternates S every step
    (no delay) or with a period of about 6 steps (one step of delay), so it shows as a burst of sign
    changes. A smooth S changes sign once per zero crossing, far fewer than BURST_CHANGES in BURST_STEPS
    steps. The rule asks whether such a burst occurs, not for how long: the instability of the layer
    lasts only while M(y) is near its minimum, a few percent of the run near the limit, so a duty-cycle
    rule (the former "rate > 5 %") flagged it only well below the limit (docs/theory.md).
    """
    return bool(s_burst_sign_changes >= BURST_CHANGES)


def burst_sign_changes(S, burst_window: int = BURST_STEPS) -> int:
    """s_burst_sign_changes of a whole window of samples at once (numpy array), as OnlineMetrics counts it."""
    S = np.asarray(S, dtype=float)
    flips = np.nonzero(S[1:] * S[:-1] < 0.0)[0] + 1  # pair index of each sign change
    if not len(flips):
        return 0
    counts = np.arange(1, len(flips) + 1) - np.searchsorted(flips, flips - burst_window, side="right")
    return int(counts.max())


class OnlineMetrics:
    """Accumulates the metrics one sample at a time; O(1) memory."""

    def __init__(self, window_start: float, burst_window: int = BURST_STEPS):
        self.window_start = window_start
        self.burst_window = burst_window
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
                self.recent.append(self.pairs)
                while self.recent[0] <= self.pairs - self.burst_window:
                    self.recent.popleft()
                self.burst = max(self.burst, len(self.recent))
        self.prev = (u, S)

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
        if self.prev is not None:
            u, S = np.concatenate(([self.prev[0]], u)), np.concatenate(([self.prev[1]], S))
        first = self.pairs + 1  # the number of the block's first pair (u[0], u[1])
        self.pairs += len(u) - 1
        self.tv_u += float(np.sum(np.abs(np.diff(u))))
        flips = np.nonzero(S[1:] * S[:-1] < 0.0)[0] + first  # the pair numbers of the sign changes
        if len(flips):
            self.sign_changes += len(flips)
            known = np.concatenate((np.array(self.recent, dtype=np.int64), flips))
            within = np.arange(len(self.recent) + 1, len(known) + 1) - np.searchsorted(
                known, flips - self.burst_window, side="right")  # changes in the window ending at each
            self.burst = max(self.burst, int(within.max()))
            self.recent = deque(known[known > self.pairs - self.burst_window].tolist())
        self.prev = (float(u[-1]), float(S[-1]))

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
            "chattering": chattering(self.burst),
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
        self.online = OnlineMetrics(ex.grid.start + m.transient, burst_steps(feedback_delay(ex.plan)))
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
