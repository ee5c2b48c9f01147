"""Sliding mode controller of Song & Ishida (1997), Theorems 3.1 and 3.2, and its reference model.

    reference model (eq. 7)  ÿm = −am1·ym − am2·ẏm + bm·r
    error (eq. 9-10)         e = y − ym,  ė = ẏ − ẏm
    surface (eq. 15-16)      S = c1·e + ė
    bound (eq. 18)           w = |am1·ym| + |am2·ẏm| + |bm·r| + q1·|p| + c1·|ė| + q2·(ff·|ẏ| + fp·|y| + fs)
    law (eq. 17 / eq. 30)    u = −(1/q1)·sign(S)·w   or   u = −(1/q1)·sat(S/δ)·w

The reference model is advanced exactly over a step with r held (zero-order hold): with the
equilibrium x* = (bm·r/am1, 0) of the held input, x(t+h) = x* + Φ(h)·(x(t) − x*), Φ(h) = exp(A·h),
A = [[0, 1], [−am1, −am2]]. Φ is computed in closed form, so the reference adds no integration error.

Standard library only: this module runs inside the FMU, in whatever Python hosts it.
"""
from collections import namedtuple
from math import cos, cosh, exp, sin, sinh, sqrt

LAW_SAT = 0   # Theorem 3.2: boundary layer of width delta
LAW_SIGN = 1  # Theorem 3.1: discontinuous law
LAWS = {"sat": LAW_SAT, "sign": LAW_SIGN}

ControllerParams = namedtuple("ControllerParams", "q1 q2 ff fp fs p c1 delta am1 am2 bm law")
ControllerParams.__doc__ = "Design parameters of the controller (see the module docstring)."

PAPER_CONTROLLER = ControllerParams(
    q1=0.005, q2=0.1, ff=4.0, fp=0.5, fs=1000.0, p=500.0, c1=2.0, delta=0.005,
    am1=64.0, am2=16.0, bm=64.0, law=LAW_SAT,
)


def sign(x):
    """sign(x) with sign(0) = 0, as a float."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def sat(x):
    """Saturation: x clipped to [−1, 1]."""
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)


def surface(e, de, c1):
    """Sliding variable S = c1·e + ė."""
    return c1 * e + de


def bound(y, v, r, ym, vm, de, c):
    """The bounding function w(t) of eq. 18."""
    return (abs(c.am1 * ym) + abs(c.am2 * vm) + abs(c.bm * r) + c.q1 * abs(c.p) + c.c1 * abs(de)
            + c.q2 * (c.ff * abs(v) + c.fp * abs(y) + c.fs))


def switching(S, c):
    """sat(S/δ) for the boundary-layer law, sign(S) for the discontinuous law."""
    return sign(S) if c.law == LAW_SIGN else sat(S / c.delta)


def control(y, v, r, ym, vm, c):
    """The law evaluated on one sample: returns (u, e, S, w)."""
    e = y - ym
    de = v - vm
    S = surface(e, de, c.c1)
    w = bound(y, v, r, ym, vm, de, c)
    return -switching(S, c) * w / c.q1, e, S, w


def transition_matrix(am1, am2, h):
    """Φ(h) = exp(A·h) for A = [[0, 1], [−am1, −am2]], in closed form, as ((a, b), (c, d)).

    With s = −am2/2 and q² = s² − am1: exp(A·h) = e^{s·h}·(ch·I + sh·(A − s·I)), where
    (ch, sh) = (cosh qh, sinh(qh)/q), (cos ωh, sin(ωh)/ω) with ω² = −q², or (1, h) when q = 0.
    """
    s = -0.5 * am2
    q2 = s * s - am1
    if q2 > 0.0:
        q = sqrt(q2)
        ch, sh = cosh(q * h), sinh(q * h) / q
    elif q2 < 0.0:
        om = sqrt(-q2)
        ch, sh = cos(om * h), sin(om * h) / om
    else:
        ch, sh = 1.0, h
    g = exp(s * h)
    return ((g * (ch - s * sh), g * sh), (-am1 * g * sh, g * (ch + (-am2 - s) * sh)))


def reference_step(ym, vm, r, phi, am1, bm):
    """Advance the reference model exactly over one step with r held, given Φ = transition_matrix."""
    y_eq = bm * r / am1
    dy = ym - y_eq
    (a, b), (c, d) = phi
    return y_eq + a * dy + b * vm, c * dy + d * vm
