"""Sliding mode controller of Song & Ishida (1997), Theorems 3.1 and 3.2, and its reference model.

    reference model (eq. 7)  ÿm = −am1·ym − am2·ẏm + bm·r
    error (eq. 9-10)         e = y − ym,  ė = ẏ − ẏm
    surface (eq. 15-16)      S = c1·e + ė
    bound (eq. 18)           w = |am1·ym| + |am2·ẏm| + |bm·r| + q1·|p| + c1·|ė| + q2·(ff·|ẏ| + fp·|y| + fs)
    law (eq. 17 / eq. 30)    u = −(1/q1)·sign(S)·w   or   u = −(1/q1)·sat(S/δ)·w

Two sampling-aware laws (docs/theory.md §13) use the nominal input gain b̂ = gain_nominal/M_nominal,
the step h, the bound K = w/q1 (U = min(K, u_max), u_max = 0: no bound beyond K) and the loop delay
D = q + f steps (q whole, 0 <= f < 1) between a command and the plant:

    pending p_k = f·u_(k−q−1) + u_(k−q) + ... + u_(k−1)    the commands sent, not yet applied at t_k
    implicit     u_k = proj_[−U, U](−S_k/(h·b̂) − p_k)
    equivalent   ψ_k = ψ_(k−1) + λ·(S_k − S_(k−1) − h·b̂·ū_(k−1) − ψ_(k−1)),   ū_(k−1) = f·u_(k−q−2) + (1−f)·u_(k−q−1)
                 u_k = proj_[−U, U](−(S_k + (D + 1)·ψ_k)/(h·b̂) − p_k)

implicit is the backward-Euler sign law u_k ∈ −K·Sgn(Ŝ(t_k + (D + 1)·h)) with the nominal prediction
Ŝ = S_k + h·b̂·(p_k + u_k); equivalent sets the prediction Ŝ(t_k + (D + 1)·h) = S_k + (D + 1)·ψ_k +
h·b̂·(p_k + u_k) to zero, ψ the low-passed one-step estimate of h·φ in S_(k+1) = S_k + h·b·ū_k + h·φ_k.
The commands u_j are those sent (clipped), 0 before the first.

The reference model is advanced exactly over a step with r held (zero-order hold): with the
equilibrium x* = (bm·r/am1, 0) of the held input, x(t+h) = x* + Φ(h)·(x(t) − x*), Φ(h) = exp(A·h),
A = [[0, 1], [−am1, −am2]]. Φ is computed in closed form, so the reference adds no integration error.

Standard library only: this module runs inside the FMU, in whatever Python hosts it.
"""
from collections import namedtuple
from math import cos, cosh, exp, floor, inf, sin, sinh, sqrt

LAW_SAT = 0   # Theorem 3.2: boundary layer of width delta
LAW_SIGN = 1  # Theorem 3.1: discontinuous law
LAW_IMPLICIT = 2    # implicit (backward) Euler sign law (Acary & Brogliato 2010)
LAW_EQUIVALENT = 3  # discrete equivalent control, one-step-delayed estimate (Su, Drakunov & Özgüner 2000)
LAWS = {"sat": LAW_SAT, "sign": LAW_SIGN, "implicit": LAW_IMPLICIT, "equivalent": LAW_EQUIVALENT}
MAX_LOOP_DELAY = 1000.0  # steps: the command buffer holds floor(loop_delay) + 2 commands
DELAY_TOL = 1e-9  # a loop_delay within this of a whole number is that number

ControllerParams = namedtuple(
    "ControllerParams", "q1 q2 ff fp fs p c1 delta am1 am2 bm law M_nominal gain_nominal estimator_gain loop_delay u_max",
    defaults=(30.0, 13.59, 0.1, 0.0, 0.0))
ControllerParams.__doc__ = "Design parameters of the controller (see the module docstring)."

PAPER_CONTROLLER = ControllerParams(
    q1=0.005, q2=0.1, ff=4.0, fp=0.5, fs=1000.0, p=500.0, c1=2.0, delta=0.005,
    am1=64.0, am2=16.0, bm=64.0, law=LAW_SAT,
    M_nominal=30.0, gain_nominal=13.59, estimator_gain=0.1, loop_delay=0.0, u_max=0.0,
)

DELTA_RULE = ("the sat law needs h < delta/6900 s to stay inside the layer (Gauss-Seidel, delta_min = 6 863*h "
              "with the paper's constants; h < delta/13800 s with one step of delay, as in Jacobi): "
              "25 is clean at h = 1 ms, the paper's 0.005 needs h < 0.73 us")
START_CONTROLLER = PAPER_CONTROLLER._replace(delta=25.0)
"""The SlidingModeController FMU's start values: the paper's, with delta = 25 (as in quickstart.yaml),
clean at the FMUs' default step of 1 ms (DELTA_RULE); the paper's delta = 0.005 is one setting away."""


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


def measure(y, v, r, ym, vm, c):
    """(e, S, w) of one sample, computed as control() computes them."""
    e = y - ym
    de = v - vm
    return e, surface(e, de, c.c1), bound(y, v, r, ym, vm, de, c)


def delay_split(D):
    """(q, f) with D = q + f, q whole (a float), 0 <= f < 1; within DELAY_TOL of a whole number, f = 0."""
    q = floor(D + DELAY_TOL)
    f = D - q
    return float(q), (0.0 if f < DELAY_TOL else f)


def command_bound(w, c):
    """U = K = w/q1, or u_max when that is smaller (u_max = 0: no bound beyond K)."""
    K = w / c.q1
    return K if c.u_max == 0.0 else (c.u_max if c.u_max < K else K)


def clip(x, U):
    """The projection of x onto [−U, U]."""
    return U if x > U else (-U if x < -U else x)


def pending(sent, f):
    """f·u_(k−q−1) + u_(k−q) + ... + u_(k−1): sent holds u_(k−q−2) ... u_(k−1), oldest first (q + 2 items)."""
    total = f * sent[1]
    for i in range(2, len(sent)):
        total = total + sent[i]
    return total


def applied(sent, f):
    """ū_(k−1) = f·u_(k−q−2) + (1 − f)·u_(k−q−1), the command the plant applied over [t_(k−1), t_k)."""
    return f * sent[0] + (1.0 - f) * sent[1]


def estimate(psi, S, S_prev, applied_prev, hb, lam):
    """ψ_k: the low-passed one-step estimate of h·φ from S_k − S_(k−1) − h·b̂·ū_(k−1)."""
    raw = S - S_prev - hb * applied_prev
    return psi + lam * (raw - psi)


def implicit_command(S, pend, hb, U):
    """The implicit law: u_k = proj_[−U, U](−S_k/(h·b̂) − p_k)."""
    return clip(-S / hb - pend, U)


def equivalent_command(S, psi, pend, D, hb, U):
    """The equivalent law: u_k = proj_[−U, U](−(S_k + (D + 1)·ψ_k)/(h·b̂) − p_k)."""
    return clip(-(S + (D + 1.0) * psi) / hb - pend, U)


def model_law(S, w, h, c, S_prev, psi, sent):
    """(u_k, ψ_k) of the implicit or equivalent law; S_prev is None on the first sample (ψ stays)."""
    q, f = delay_split(c.loop_delay)
    hb = h * (c.gain_nominal / c.M_nominal)
    U = command_bound(w, c)
    pend = pending(sent, f)
    if c.law == LAW_IMPLICIT:
        return implicit_command(S, pend, hb, U), psi
    if S_prev is not None:
        psi = estimate(psi, S, S_prev, applied(sent, f), hb, c.estimator_gain)
    return equivalent_command(S, psi, pend, q + f, hb, U), psi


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


def check(c):
    """Reject parameter values for which the law or the reference model is undefined."""
    if (c.law == 0 or c.law == 1) and c.q1 > 0.0 and c.delta > 0.0 and c.am1 > 0.0 and c.am2 > 0.0 \
            and 0.0 <= c.loop_delay <= MAX_LOOP_DELAY:
        return  # the common case, tested without a loop (this runs when a parameter changed)
    if c.law not in (0, 1, 2, 3):
        raise ValueError(f"law must be 0 (sat) or 1 (sign), 2 (implicit) or 3 (equivalent), got {c.law}")
    for name in ("q1", "delta", "am1", "am2") + (("M_nominal", "gain_nominal", "estimator_gain") if c.law > 1 else ()):
        if not getattr(c, name) > 0.0:
            raise ValueError(f"{name} must be > 0, got {getattr(c, name)}")
    if c.law > 1 and not c.estimator_gain <= 1.0:
        raise ValueError(f"estimator_gain must be <= 1, got {c.estimator_gain}")
    if c.law > 1 and not 0.0 <= c.u_max < inf:
        raise ValueError(f"u_max must be >= 0 and finite (0: no bound beyond K), got {c.u_max}")
    if not 0.0 <= c.loop_delay <= MAX_LOOP_DELAY:
        raise ValueError(f"loop_delay must be >= 0 and <= {MAX_LOOP_DELAY:g} steps, got {c.loop_delay}")
