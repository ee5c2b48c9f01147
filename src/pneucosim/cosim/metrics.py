"""Tracking and chattering metrics, accumulated online at every communication step.

Chattering is a per-step phenomenon, so the metrics see every step, not the decimated trace.
Samples with t >= start + transient form the window "after the transient".

    max_abs_error                  max |e| over the whole run
    max_abs_error_after_transient  max |e| in the window
    rms_error_after_transient      sqrt(mean e²) in the window
    tv_u_per_s                     Σ|u_k − u_(k−1)| over the window, per second
    s_sign_change_rate             fraction of window steps where S changes sign (S_k·S_(k−1) < 0)
    max_abs_S_over_delta           max |S|/δ in the window
    s_burst_sign_changes           most sign changes of S within any BURST_STEPS consecutive window steps
    chattering                     see CHATTERING_RULE
"""
from __future__ import annotations

import math
from collections import deque

from ..errors import DivergenceError
from .observer import Observer

BURST_STEPS = 16
BURST_CHANGES = 4
CHATTERING_RULE = (f"chattering = s_burst_sign_changes >= {BURST_CHANGES}: after the transient, S changes "
                   f"sign at least {BURST_CHANGES} times within some {BURST_STEPS} consecutive steps")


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


class OnlineMetrics:
    """Accumulates the metrics one sample at a time; O(1) memory."""

    def __init__(self, window_start: float):
        self.window_start = window_start
        self.max_abs_error = 0.0
        self.max_abs_error_after = 0.0
        self.sum_e2 = 0.0
        self.count = 0
        self.pairs = 0
        self.sign_changes = 0
        self.tv_u = 0.0
        self.max_s_over_delta = 0.0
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
        if self.prev is not None:
            u0, S0 = self.prev
            self.pairs += 1
            self.tv_u += abs(u - u0)
            if S * S0 < 0.0:
                self.sign_changes += 1
                self.recent.append(self.pairs)
                while self.recent[0] <= self.pairs - BURST_STEPS:
                    self.recent.popleft()
                self.burst = max(self.burst, len(self.recent))
        self.prev = (u, S)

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
            "s_burst_sign_changes": self.burst,
            "chattering": chattering(self.burst),
        }


class MetricsObserver(Observer):
    """Feeds OnlineMetrics from the error, command, surface and boundary signals after every step."""

    def reads(self, plan):
        m = plan.scenario.metrics
        return [m.error, m.command, m.surface, m.boundary]

    def post_init(self, ex, t):
        m = ex.plan.scenario.metrics
        self.online = OnlineMetrics(ex.grid.start + m.transient)
        self.slots = [ex.buffer(r) for r in (m.error, m.command, m.surface, m.boundary)]

    def post_step(self, ex, k, t):
        (e, i), (u, j), (S, m), (d, n) = self.slots
        self.online.update(t, e[i], u[j], S[m], d[n])

    def result(self) -> dict:
        return self.online.result()
