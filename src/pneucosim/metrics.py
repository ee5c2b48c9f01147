"""Tracking and chattering metrics, accumulated online at every communication step.

Chattering is a per-step phenomenon, so the metrics see every step, not the decimated trace.
Samples with t >= start + transient form the window "after the transient".

    max_abs_error                  max |e| over the whole run
    max_abs_error_after_transient  max |e| in the window
    rms_error_after_transient      sqrt(mean e²) in the window
    tv_u_per_s                     Σ|u_k − u_(k−1)| over the window, per second
    s_sign_change_rate             fraction of window steps where S changes sign (S_k·S_(k−1) < 0)
    max_abs_S_over_delta           max |S|/δ in the window
    chattering                     see CHATTERING_RULE
"""
from __future__ import annotations

import math

from .errors import DivergenceError
from .master import Observer

SIGN_CHANGE_LIMIT = 0.05
CHATTERING_RULE = (f"chattering = s_sign_change_rate > {SIGN_CHANGE_LIMIT}: after the transient, "
                   f"S changes sign on more than {SIGN_CHANGE_LIMIT:.0%} of the steps")


def chattering(s_sign_change_rate: float) -> bool:
    """The one chattering rule, shared by metrics.json and the boundary search."""
    return bool(s_sign_change_rate > SIGN_CHANGE_LIMIT)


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
            self.sign_changes += S * S0 < 0.0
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
            "chattering": chattering(rate),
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
        (e, i), (u, j), (S, l), (d, n) = self.slots
        self.online.update(t, e[i], u[j], S[l], d[n])

    def result(self) -> dict:
        return self.online.result()
