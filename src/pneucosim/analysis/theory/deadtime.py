"""The sampled layer loop with a feedback delay of D = q + f steps: polynomial, Jury limit, dead time.

D is the coupling's own delay (0 Gauss-Seidel, 1 Jacobi) plus the actuator dead time τ/h. With
q = floor(D) and f = D − q, the acceleration held over [t_k, t_k+1) is −g·S_(k−q−1) on the first f·h
of the step and −g·S_(k−q) on the rest (α = 1 − f). Integrated exactly over the step (docs/theory.md §10):

    ė_(k+1) = ė_k + h·(f·a1 + α·a2)
    e_(k+1) = e_k + h·ė_k + h²/2·((1 − α²)·a1 + α²·a2)

and with G = g·h, γ = c1·h the characteristic polynomial is

    P(z) = z^(q+1)·(z − 1)² + G·[z·N2(z) + N1(z)]
    N2(z) = (z − 1)(α + γα²/2) + γα,   N1(z) = (z − 1)(f + γ(1 − α²)/2) + γf

(degree q + 3; for f = 0 the factor z drops out and P is the undelayed or one-step polynomial of
theory.py). First-order approximation (γ → 0), q = 0: z² + (Gα − 1)·z + G·f, stable iff
G < 2/(1 − 2f) (a flip, f ≤ 1/4) and G < 1/f (a complex pair, f ≥ 1/4): a quarter step of delay
averages the held command over two samples and damps the alternating mode. critical_gain finds the
exact limit for any D with the Jury criterion. numpy only.
"""
from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path

import numpy as np

from ... import toolchain

RECURSION = Path(__file__).with_name("recursion.c")  # recursion's loop in C (toolchain.py)

SPLIT_TOL = 1e-9  # D within this of an integer is that integer (τ = h, 2h, ...)


def split(delay_steps: float) -> tuple[int, float]:
    """(q, f) with D = q + f, q whole, 0 <= f < 1 (an f within SPLIT_TOL of 0 or 1 rounds)."""
    if not delay_steps >= 0.0:
        raise ValueError(f"delay: expected >= 0 steps, got {delay_steps}")
    q = math.floor(delay_steps + SPLIT_TOL)
    f = delay_steps - q
    return q, (0.0 if f < SPLIT_TOL else f)


def delay_steps(coupling_delay: int, dead_time: float, h: float) -> float:
    """D = the coupling's delay (0 or 1 step) + τ/h."""
    return coupling_delay + dead_time / h


def characteristic(G: float, gamma: float, D: float) -> np.ndarray:
    """Coefficients (highest power first) of P(z) for a total delay of D steps (module docstring)."""
    q, f = split(D)
    alpha = 1.0 - f
    n2 = np.array([alpha + gamma * alpha ** 2 / 2.0, gamma * alpha - alpha - gamma * alpha ** 2 / 2.0])
    if f == 0.0:  # z^q·(z − 1)² + G·N2(z)
        p = np.zeros(q + 3)
        p[:3] = [1.0, -2.0, 1.0]
        p[-2:] += G * n2
        return p
    n1 = np.array([f + gamma * (1.0 - alpha ** 2) / 2.0, gamma * f - f - gamma * (1.0 - alpha ** 2) / 2.0])
    p = np.zeros(q + 4)
    p[:3] = [1.0, -2.0, 1.0]
    p[-3:-1] += G * n2  # z·N2(z)
    p[-2:] += G * n1
    return p


def step_matrix(G: float, gamma: float, h: float, D: float) -> np.ndarray:
    """The one-step matrix of the error recursion, state (e, ė, S_(k−1), ..., S_(k−q−1)).

    Written from the recursion, not from the polynomial: the tests compare its eigenvalues with the
    roots of characteristic().
    """
    q, f = split(D)
    g, c1, alpha = G / h, gamma / h, 1.0 - f
    lags = q + 1  # S_(k−1) ... S_(k−q−1) are kept
    n = 2 + lags
    A = np.zeros((n, n))
    A[:2, :2] = [[1.0, h], [0.0, 1.0]]
    b2 = np.array([h * h / 2.0 * alpha ** 2, h * alpha])        # acceleration −g·S_(k−q)
    b1 = np.array([h * h / 2.0 * (1.0 - alpha ** 2), h * f])    # acceleration −g·S_(k−q−1)

    def add(column_of_S, b):  # S_(k−j) is c1·e + ė for j = 0, else the stored lag j
        if column_of_S == 0:
            A[:2, :2] -= g * np.outer(b, [c1, 1.0])
        else:
            A[:2, 1 + column_of_S] -= g * b

    add(q, b2)
    if f:
        add(q + 1, b1)
    A[2, :2] = [c1, 1.0]              # the next S_(k) lag is today's S
    for j in range(1, lags):
        A[2 + j, 1 + j] = 1.0         # shift the older lags
    return A


def jury_stable(coeffs) -> bool:
    """Jury's criterion: True iff every root of the real polynomial lies strictly inside |z| = 1.

    coeffs are highest power first with a positive leading coefficient. Conditions: P(1) > 0,
    (−1)ⁿ·P(−1) > 0, |a0| < an, then in every reduced row of the Jury table |first| > |last|.
    """
    a = np.asarray(coeffs, dtype=float)
    if a[0] < 0:
        a = -a
    n = len(a) - 1
    if n == 0:
        return True
    if not (np.polyval(a, 1.0) > 0 and (-1) ** n * np.polyval(a, -1.0) > 0 and abs(a[-1]) < a[0]):
        return False
    row = a[::-1]  # ascending: a0 ... an
    while len(row) > 3:
        m = len(row) - 1
        row = np.array([row[0] * row[k] - row[m] * row[m - k] for k in range(m)])
        if not abs(row[0]) > abs(row[-1]):
            return False
    return True


def spectral_radius(G: float, gamma: float, D: float) -> float:
    return float(np.max(np.abs(np.roots(characteristic(G, gamma, D)))))


def critical_gain(gamma: float, D: float, rel_tol: float = 1e-10) -> float:
    """(g·h)_crit: the smallest G > 0 at which the loop with D steps of delay loses stability (Jury)."""
    grid = np.geomspace(1e-3, 20.0, 400)
    stable = [jury_stable(characteristic(G, gamma, D)) for G in grid]
    if not stable[0]:
        raise ValueError(f"critical_gain: unstable already at G = {grid[0]:g} (D = {D}, γ = {gamma})")
    i = stable.index(False) if False in stable else None
    if i is None:
        return math.inf
    lo, hi = grid[i - 1], grid[i]
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if jury_stable(characteristic(mid, gamma, D)) else (lo, mid)
    return 0.5 * (lo + hi)


def first_order_gain(D: float) -> float:
    """(g·h)_crit for γ → 0 in closed form where there is one: D < 1 (q = 0) and whole D = 0, 1."""
    q, f = split(D)
    if q == 0:
        return 2.0 / (1.0 - 2.0 * f) if f <= 0.25 else 1.0 / f
    if q == 1 and f == 0.0:
        return 1.0
    raise ValueError("first_order_gain: closed form only for D < 1 or D = 1; use critical_gain")


def recursion(bK, sigma, c1, delta: float, h: float, D: float, sign_law=False, w=None, vm=None, q2ff=None):
    """(S_k, e_k) of the sampled loop linearised about perfect tracking, delay D = q + f steps.

    The held acceleration of step k is a = −b_k·K_k·(law(S_j/δ) − σ̄_k), σ̄_k = (σ_k + σ_(k+1))/2,
    with j = k − q over the last (1 − f)·h of the step and j = k − q − 1 over its first f·h (S = 0
    before the first sample; e = ė = 0 there). law is sat, or sign for Theorem 3.1 (δ then only
    scales S/δ and drops out). bK, sigma, c1 are sequences over the samples (theory.Samples).
    With w, vm and q2ff (the bound w0 along the trajectory, ẏm and q2·ff; sign law) the bound's own
    dependence on the error is kept: K_j = (w0 + c1·|ė_j| + q2·ff·(|ẏm + ė_j| − |ẏm|))/q1. It centres
    and shifts the sign law's cycle; inside the layer it is second order.

    The loop runs in C (recursion.c) when it can be compiled, with the same results to the bit, else
    in Python (_recursion_python); PNEUCOSIM_KERNEL chooses as for the master's loop.
    """
    q, f = split(D)
    alpha = 1.0 - f
    w1, w2 = 0.5 * h * h * (1.0 - alpha * alpha), 0.5 * h * h * alpha * alpha
    half = 0.5 * h * h
    if len(bK) and available()[0]:
        return _recursion_c(bK, sigma, c1, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff)
    return _recursion_python(bK, sigma, c1, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff)


def recursion_burst(bK, sigma, c1, delta: float, h: float, D: float, w0: int, burst_window: int) -> int:
    """metrics.burst_sign_changes(recursion(...)[0][w0:], burst_window) (the sat law), in C without storing
    S when the library is built (the same S to the bit, so the same count), else from recursion's S."""
    q, f = split(D)
    alpha = 1.0 - f
    w1, w2 = 0.5 * h * h * (1.0 - alpha * alpha), 0.5 * h * h * alpha * alpha
    if len(bK) and available()[0]:
        c1 = np.asarray(c1, dtype=float)
        step = 0 if c1.ndim == 1 and c1.strides[0] == 0 else 1  # one value at every sample (np.broadcast_to)
        columns = [np.ascontiguousarray(x, dtype=float) for x in (bK, sigma, c1 if step else c1[:1])]
        count = _compiled()[0][1](columns[0].ctypes.data, columns[1].ctypes.data, columns[2].ctypes.data, step,
                                  len(columns[0]), delta, h, q, f, alpha, 0.5 * h * h, w1, w2, 0, None, None, None,
                                  w0, burst_window)
        if count >= 0:
            return int(count)
    from ...cosim.metrics import burst_sign_changes
    return burst_sign_changes(recursion(bK, sigma, c1, delta, h, D)[0][w0:], burst_window)


def available() -> tuple[bool, str | None]:
    """(whether recursion runs in C, why not); PNEUCOSIM_KERNEL=c raises when it cannot."""
    return toolchain.chosen(_compiled, "the compiled recursion")


@functools.cache
def _compiled():
    lib, why = toolchain.load(RECURSION, ctypes.CDLL)
    if lib is None:
        return None, why
    function = lib.pc_recursion
    function.restype = None
    p, d, z = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t
    function.argtypes = [p, p, p, z, d, d, z, d, d, d, d, d, ctypes.c_int, p, p, p, p, p, p]
    burst = lib.pc_recursion_burst
    burst.restype = ctypes.c_long
    burst.argtypes = [p, p, p, z, z, d, d, z, d, d, d, d, d, ctypes.c_int, p, p, p, z, z]
    return (function, burst), None


def _recursion_c(bK, sigma, c1, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff):
    columns = [np.ascontiguousarray(x, dtype=float) for x in (bK, sigma, c1)]
    extra = [None] * 3 if w is None else [np.ascontiguousarray(x, dtype=float) for x in (w, vm, q2ff)]
    n = len(columns[0])
    Ss, es, ds = np.empty(q + 1 + n), np.empty(n), np.empty(q + 1 + n)
    address = lambda x: None if x is None else x.ctypes.data
    _compiled()[0][0](*map(address, columns), n, delta, h, q, f, alpha, half, w1, w2, int(bool(sign_law)),
                   *map(address, extra), Ss.ctypes.data, es.ctypes.data, ds.ctypes.data)
    return Ss[q + 1:], es


def _recursion_python(bK, sigma, c1, delta, h, q, f, alpha, half, w1, w2, sign_law, w, vm, q2ff):
    bK, sigma, c1 = list(bK), list(sigma), list(c1)
    n = len(bK)
    pad = q + 1  # S_(k−j) = Ss[pad + k − j]: zeros before the first sample
    Ss, es, ds = [0.0] * (pad + n), [0.0] * n, [0.0] * (pad + n)
    e = de = 0.0
    if w is not None:
        w, vm, q2ff = list(w), list(vm), list(q2ff)

    def gain_of(k, de_j):
        if w is None:
            return bK[k]
        return bK[k] * (1.0 + (c1[k] * abs(de_j) + q2ff[k] * (abs(vm[k] + de_j) - abs(vm[k]))) / w[k])

    def law(x):
        if sign_law:
            return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)
        return 1.0 if x > 1.0 else -1.0 if x < -1.0 else x

    for k in range(n - 1):
        S = c1[k] * e + de
        Ss[pad + k], es[k], ds[pad + k] = S, e, de
        drift = 0.5 * (sigma[k] + sigma[k + 1])
        j = pad + k - q
        a2 = -gain_of(k, ds[j]) * law(Ss[j] / delta) + bK[k] * drift
        if f == 0.0:
            e, de = e + h * de + half * a2, de + h * a2
        else:
            a1 = -gain_of(k, ds[j - 1]) * law(Ss[j - 1] / delta) + bK[k] * drift
            e, de = e + h * de + w1 * a1 + w2 * a2, de + h * (f * a1 + alpha * a2)
    Ss[-1], es[-1] = c1[-1] * e + de, e
    S_out, e_out = np.array(Ss[pad:]), np.array(es)
    return S_out, e_out
