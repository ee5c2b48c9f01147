"""Plant of Song & Ishida (1997), Sec. 4: a pneumatic cylinder with load-dependent mass.

    M(y)·ÿ + F(M, ẏ) = gain·(u + d(t, y))
    M(y)       = M0 + M1·|sin y|
    F(M, ẏ)    = (friction_coulomb·M + friction_stribeck·exp(−|ẏ|/stribeck_velocity))·sign(ẏ)
    d(t, y)    = disturbance_amplitude·sin t·sin y / (1 + |y|)

The paper prints friction_stribeck = −250; the physical Stribeck form (extra friction at low speed) has
+250. sign(0) = 0: a piston at rest feels no friction from this model, so the equations are symmetric
and an exactly balanced state stays at rest.

Standard library only: this module runs inside the FMU, in whatever Python hosts it.
Every function is pure; the FMU class, the reference solver, the theory and the tests all call these.

Dead time τ: the plant applies u(t − τ), the input as the master delivered it τ seconds earlier, held
over each of its steps (and 0 before the first one). advance_pieces integrates one step across the
switching instants t_j + τ that fall inside it: the RK4 substep holding a switch is split there.

Quantization (quantize): a sensor that resolves y and v to multiples of a quantum, and a D/A converter
that applies u rounded to a multiple of its quantum; a quantum of 0 leaves the value as it is.
"""
from collections import namedtuple
from math import ceil, exp, inf, isfinite, sin

SWITCH_TOL = 1e-9  # a switch within SWITCH_TOL·h of a substep boundary is at that boundary
MAX_SUBSTEPS = 1e7  # a step that needs more RK4 substeps than this is refused (it would seem to hang)

CylinderParams = namedtuple(
    "CylinderParams",
    "M0 M1 gain friction_coulomb friction_stribeck stribeck_velocity disturbance_amplitude",
)
CylinderParams.__doc__ = "Physical parameters of the plant (see the module docstring for the equations)."

PAPER_CYLINDER = CylinderParams(
    M0=30.0, M1=70.0, gain=13.59, friction_coulomb=3.25, friction_stribeck=-250.0,
    stribeck_velocity=20.0, disturbance_amplitude=100.0,
)


def check_plant_step(max_step, tau, h):
    """What both plants check before a step (fmu_src/c/plant.h restates it): max_step > 0, a finite dead
    time >= 0 and at most MAX_SUBSTEPS substeps in a step of h; ValueError naming the option otherwise."""
    if not max_step > 0.0:
        raise ValueError(f"max_step must be > 0, got {max_step}")
    if not 0.0 <= tau < inf:
        raise ValueError(f"dead_time must be >= 0 and finite, got {tau}")
    if not h / max_step <= MAX_SUBSTEPS:
        raise ValueError(f"a step of {h:g} s needs more than {MAX_SUBSTEPS:g} substeps of max_step = {max_step:g} s")


def sign(x):
    """sign(x) with sign(0) = 0, as a float."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def mass(y, p):
    """Load mass M(y) = M0 + M1·|sin y|."""
    return p.M0 + p.M1 * abs(sin(y))


def friction(M, v, p):
    """Friction and compression force F(M, ẏ)."""
    return (p.friction_coulomb * M + p.friction_stribeck * exp(-abs(v) / p.stribeck_velocity)) * sign(v)


def disturbance(t, y, p):
    """External disturbance d(t, y), in the units of the command u."""
    return p.disturbance_amplitude * sin(t) * sin(y) / (1.0 + abs(y))


def acceleration(t, y, v, u, p):
    """ÿ = (gain·(u + d) − F) / M."""
    M = mass(y, p)
    return (p.gain * (u + disturbance(t, y, p)) - friction(M, v, p)) / M


def rk4_step(t, y, v, u, dt, p):
    """One classical Runge-Kutta step of (ẏ, v̇) = (v, ÿ) over dt with u held."""
    half = 0.5 * dt
    a1 = acceleration(t, y, v, u, p)
    y2, v2 = y + half * v, v + half * a1
    a2 = acceleration(t + half, y2, v2, u, p)
    y3, v3 = y + half * v2, v + half * a2
    a3 = acceleration(t + half, y3, v3, u, p)
    y4, v4 = y + dt * v3, v + dt * a3
    a4 = acceleration(t + dt, y4, v4, u, p)
    y_next = y + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return y_next, v_next


def substeps(h, max_step):
    """Number of equal RK4 substeps for a communication step h: ceil(h/max_step), at least 1.

    A relative slack of 1e-9 keeps h = n·max_step (up to rounding) at n substeps, not n + 1.
    """
    return max(1, ceil(h / max_step * (1.0 - 1e-9)))


def advance(t, y, v, u, h, max_step, p):
    """Integrate the plant from t over one communication step h with u held (ZOH input).

    Substep i starts at t + i·dt, computed from the integer i (never accumulated).
    """
    n = substeps(h, max_step)
    dt = h / n
    for i in range(n):
        y, v = rk4_step(t + i * dt, y, v, u, dt, p)
    return y, v


def applied_input(history, s):
    """u applied at time s from history ((t_j, u_j), ...) ascending: the last u_j with t_j <= s, else 0."""
    value = 0.0
    for t_j, u_j in history:
        if t_j > s:
            break
        value = u_j
    return value


def held_pieces(t, history, tau, h, max_step):
    """The RK4 pieces (start, length, u) of one step over [t, t + h] with the input u(s − τ) applied
    from history, the delivered inputs (t_j, u_j) ascending.

    The substeps are those of advance (ceil(h/max_step) equal ones); a substep that holds a switching
    instant t_j + τ is split into two pieces there, so the held input is integrated exactly. A switch
    within SWITCH_TOL·h of a substep boundary counts as on it (τ = h, 2h, ... then splits nothing).
    Over each piece the input is the one applied at its midpoint. Both plants step through these.
    """
    n = substeps(h, max_step)
    dt = h / n
    eps = SWITCH_TOL * h
    switches = sorted(t_j + tau for t_j, _ in history if t + eps < t_j + tau < t + h - eps)
    for i in range(n):
        a, b = t + i * dt, t + (i + 1) * dt
        inside = [s for s in switches if a + eps < s < b - eps]
        if not inside:
            yield a, dt, applied_input(history, a + 0.5 * dt - tau)
            continue
        cuts = [a, *inside, b]
        for lo, hi in zip(cuts, cuts[1:]):
            yield lo, hi - lo, applied_input(history, 0.5 * (lo + hi) - tau)


def advance_delayed(t, y, v, history, tau, h, max_step, p):
    """Integrate over [t, t + h] applying u(s − τ) from history, the delivered inputs (t_j, u_j), in
    the pieces of held_pieces."""
    for start, length, u in held_pieces(t, history, tau, h, max_step):
        y, v = rk4_step(start, y, v, u, length, p)
    return y, v


def quantize(x, quantum):
    """x rounded to the nearest multiple of quantum (half to even); x itself when quantum is 0, or when
    x/quantum is not finite (a quantum below x's own resolution, or an x that is not finite)."""
    if quantum == 0.0:
        return x
    steps = x / quantum
    return quantum * round(steps) if isfinite(steps) else x


def prune_history(history, t, tau):
    """Drop the inputs that can no longer apply from time t on (keep the one in force at t − τ)."""
    while len(history) > 1 and history[1][0] <= t - tau:
        history.popleft()
    return history
