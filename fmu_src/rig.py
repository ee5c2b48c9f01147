"""The rig of Song & Ishida (1997), Sec. 5: a two-chamber cylinder driven by two proportional pressure
valves, with LuGre friction. SI units inside; y in mm and u in the paper's command units outside.

    piston     M·ẍ = F_p − F_f,   F_p = A1·p1 − A2·p2 − p_atm·(A1 − A2)          (horizontal)
    friction   ż = v − σ0·|v|·z/g(v),   g(v) = F_c + (F_s − F_c)·exp(−(v/v_s)²)    (LuGre)
               F_f = σ0·z + σ1·exp(−(v/v_s)²)·ż + σ2·v
    chambers   V1 = V01 + A1·x,   V2 = V02 + A2·(stroke − x)                        (polytropic, n)
               ṗ1 = n·(R·T·ṁ1 − p1·A1·ẋ)/V1,   ṗ2 = n·(R·T·ṁ2 + p2·A2·ẋ)/V2
    valves     σ̈i = ω_v²·(clip((p_ci − pi)/Δp_band, −1, 1) − σi) − 2ζ_v·ω_v·σ̇i,  ω_v = 2π·f_v
               s = clip(σi, −1, 1);  s > 0: ṁi = s·C·ρ0·p_s·φ(pi/p_s)  (supply to chamber)
                                     s < 0: ṁi = s·C·ρ0·pi·φ(p_atm/pi) (chamber to exhaust)
               φ(r) = 1 (r ≤ b), √(1 − ((r − b)/(1 − b))²) (b < r < 1), 0 (r ≥ 1)     (ISO 6358)
    commands   F_cmd = κ·u,  p_c1 = p1_rest + F_cmd/(2·A1),  p_c2 = p2_rest − F_cmd/(2·A2), each clipped
               to [p_command_min, p_command_max] and, with dac_bits > 0, rounded to one of the
               2^dac_bits levels of a D/A converter over that range.
    rest       p1_rest = (A2·p2_rest + p_atm·(A1 − A2))/A1: zero net force at u = 0.

With ideal valves (pi = p_ci at once) M·ẍ = κ·u − F_f: with y = 1000·x mm and κ = 0.01359 N this is
eq. (3)'s ÿ = 13.59·u/M.

The state is the tuple (x, v, p1, p2, z, σ1, σ̇1, σ2, σ̇2). Travel ends (inelastic stops): after each
RK4 substep x is clipped to [0, stroke] and a velocity pointing out of the travel is set to 0; the
net force then holds the piston at the end until it pulls it back. No shipped scenario reaches them.

Standard library only: this module runs inside the FMU. Every function is pure; the FMU class, the
reference solver, the theory and the tests call these.
"""
from collections import namedtuple
from math import exp, pi, sqrt

try:  # one rule for both plants: the substeps, the delayed input's pieces, the rounding
    from .cylinder import held_pieces, quantize, substeps
except ImportError:  # inside the FMU, where the modules sit side by side
    from cylinder import held_pieces, quantize, substeps

RigParams = namedtuple(
    "RigParams",
    "bore rod_diameter stroke x0 V01 V02 p_supply p_atm p2_rest p_command_min p_command_max "
    "n_poly R_gas T_gas C_valve b_valve rho0 f_v zeta_v dp_band kappa F_s F_c v_s sigma0 sigma1 sigma2 M0 dac_bits",
)
RigParams.__doc__ = "Physical parameters of the rig (see the module docstring for the equations)."

_P_ATM = 101325.0
_A1 = pi * 0.063 * 0.063 / 4.0
BASELINE_RIG = RigParams(
    bore=0.063, rod_diameter=0.020, stroke=0.300, x0=0.125, V01=2.0e-5, V02=2.0e-5,
    p_supply=701325.0, p_atm=_P_ATM, p2_rest=_P_ATM + 250000.0,
    p_command_min=_P_ATM + 5000.0, p_command_max=701325.0 - 50000.0,
    n_poly=1.2, R_gas=287.0, T_gas=293.15, C_valve=1.0e-8, b_valve=0.3, rho0=1.185, f_v=30.0, zeta_v=0.7, dp_band=20000.0,
    kappa=0.01359, F_s=0.01e6 * _A1, F_c=0.8 * 0.01e6 * _A1, v_s=0.010,
    sigma0=1.0e6, sigma1=1.1e3, sigma2=60.0, M0=30.0, dac_bits=0.0,
)
VALVE_CLASSES = {  # f_v [Hz], C_valve [m³/(s·Pa)], dp_band [Pa]
    "fast": {"f_v": 100.0, "C_valve": 2.0e-8, "dp_band": 10000.0},
    "baseline": {"f_v": 30.0, "C_valve": 1.0e-8, "dp_band": 20000.0},
    "slow": {"f_v": 10.0, "C_valve": 0.5e-8, "dp_band": 40000.0},
}

Derived = namedtuple("Derived", "A1 A2 p1_rest omega")


def derived(p):
    """The areas, the head-side rest pressure and the valves' natural frequency of the parameters."""
    A1 = pi * p.bore * p.bore / 4.0
    A2 = A1 - pi * p.rod_diameter * p.rod_diameter / 4.0
    p1_rest = (A2 * p.p2_rest + p.p_atm * (A1 - A2)) / A1
    return Derived(A1, A2, p1_rest, 2.0 * pi * p.f_v)


def clip(x, lo, hi):
    """x limited to [lo, hi]."""
    return lo if x < lo else (hi if x > hi else x)


def dac(pc, p):
    """A pressure command clipped to the command range and, with dac_bits > 0, rounded to its levels."""
    pc = clip(pc, p.p_command_min, p.p_command_max)
    if p.dac_bits > 0.0:
        q = (p.p_command_max - p.p_command_min) / (2.0 ** p.dac_bits - 1.0)
        pc = p.p_command_min + quantize(pc - p.p_command_min, q)
    return pc


def commands(u, p, d):
    """The two valve pressure commands (p_c1, p_c2) [Pa] for the command u."""
    force = p.kappa * u
    return dac(d.p1_rest + force / (2.0 * d.A1), p), dac(p.p2_rest - force / (2.0 * d.A2), p)


def pneumatic_force(p1, p2, p, d):
    """F_p = A1·p1 − A2·p2 − p_atm·(A1 − A2) [N]."""
    return d.A1 * p1 - d.A2 * p2 - p.p_atm * (d.A1 - d.A2)


def flow_function(r, b):
    """ISO 6358's φ(r) of the pressure ratio r = downstream/upstream."""
    if r <= b:
        return 1.0
    if r >= 1.0:
        return 0.0
    q = (r - b) / (1.0 - b)
    return sqrt(1.0 - q * q)


def mass_flow(sigma, pi_, p):
    """ṁ into a chamber at pressure pi_ [kg/s] for the poppet opening σ (clipped to [−1, 1])."""
    s = clip(sigma, -1.0, 1.0)
    if s > 0.0:
        return s * p.C_valve * p.rho0 * p.p_supply * flow_function(pi_ / p.p_supply, p.b_valve)
    if s < 0.0:
        return s * p.C_valve * p.rho0 * pi_ * flow_function(p.p_atm / pi_, p.b_valve)
    return 0.0


def stribeck(v, p):
    """exp(−(v/v_s)²): the Stribeck shape of the LuGre friction."""
    q = v / p.v_s
    return exp(-q * q)


def steady_friction(shape, p):
    """g(v) = F_c + (F_s − F_c)·shape, shape = stribeck(v, p): the LuGre force of sliding at a steady v."""
    return p.F_c + (p.F_s - p.F_c) * shape


def lugre(v, z, p):
    """(ż, F_f): the bristle rate and the friction force of the LuGre model."""
    shape = stribeck(v, p)
    g = steady_friction(shape, p)
    dz = v - p.sigma0 * abs(v) * z / g
    return dz, p.sigma0 * z + p.sigma1 * shape * dz + p.sigma2 * v


def derivatives(state, pc1, pc2, p, d):
    """The rates of the state (x, v, p1, p2, z, σ1, σ̇1, σ2, σ̇2) with the commands pc1, pc2 held."""
    x, v, p1, p2, z, s1, w1, s2, w2 = state
    dz, friction = lugre(v, z, p)
    acc = (pneumatic_force(p1, p2, p, d) - friction) / p.M0
    rt = p.R_gas * p.T_gas
    dp1 = p.n_poly * (rt * mass_flow(s1, p1, p) - p1 * d.A1 * v) / (p.V01 + d.A1 * x)
    dp2 = p.n_poly * (rt * mass_flow(s2, p2, p) + p2 * d.A2 * v) / (p.V02 + d.A2 * (p.stroke - x))
    om2, damp = d.omega * d.omega, 2.0 * p.zeta_v * d.omega
    dw1 = om2 * (clip((pc1 - p1) / p.dp_band, -1.0, 1.0) - s1) - damp * w1
    dw2 = om2 * (clip((pc2 - p2) / p.dp_band, -1.0, 1.0) - s2) - damp * w2
    return (v, acc, dp1, dp2, dz, w1, dw1, w2, dw2)


def _axpy(a, k, state):
    """state + a·k, component by component."""
    return tuple(s + a * r for s, r in zip(state, k))


def end_stop(state, p):
    """The travel ends: x clipped to [0, stroke], an outward velocity set to 0 (inelastic stops)."""
    x, v = state[0], state[1]
    if x < 0.0:
        return (0.0, v if v > 0.0 else 0.0, *state[2:])
    if x > p.stroke:
        return (p.stroke, v if v < 0.0 else 0.0, *state[2:])
    return state


def rk4_step(state, pc1, pc2, dt, p, d):
    """One classical Runge-Kutta step over dt with the commands held, then the end stops."""
    half = 0.5 * dt
    k1 = derivatives(state, pc1, pc2, p, d)
    k2 = derivatives(_axpy(half, k1, state), pc1, pc2, p, d)
    k3 = derivatives(_axpy(half, k2, state), pc1, pc2, p, d)
    k4 = derivatives(_axpy(dt, k3, state), pc1, pc2, p, d)
    sixth = dt / 6.0
    new = tuple(s + sixth * (a + 2.0 * b + 2.0 * c + e) for s, a, b, c, e in zip(state, k1, k2, k3, k4))
    return end_stop(new, p)


def rest_state(p, d):
    """At rest at x0: the rest pressures, no bristle deflection, both poppets closed."""
    return (p.x0, 0.0, d.p1_rest, p.p2_rest, 0.0, 0.0, 0.0, 0.0, 0.0)


def advance(state, u, h, max_step, p):
    """Integrate the rig over one communication step h with u held (ZOH): ceil(h/max_step) substeps."""
    d = derived(p)
    pc1, pc2 = commands(u, p, d)
    n = substeps(h, max_step)
    dt = h / n
    for _ in range(n):
        state = rk4_step(state, pc1, pc2, dt, p, d)
    return state


def advance_delayed(t, state, history, tau, h, max_step, p):
    """Integrate over [t, t + h] applying u(s − τ) from history ((t_j, u_j), ...): the pieces of
    cylinder.held_pieces, split exactly at the switching instants t_j + τ."""
    d = derived(p)
    for _, length, u in held_pieces(t, history, tau, h, max_step):
        pc1, pc2 = commands(u, p, d)
        state = rk4_step(state, pc1, pc2, length, p, d)
    return state


def position_mm(x, y_offset, p):
    """The measured coordinate y = 1000·(x − x0) + y_offset [mm] of the piston position x [m]."""
    return 1000.0 * (x - p.x0) + y_offset
