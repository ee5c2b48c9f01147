"""δ_min(h) of the rig's sampled layer loop from its linearisation: valve, chamber compliance, mass,
friction, the sampled law and the loop delay, in one discrete-time state space.

The rig (fmu_src/rig.py) is linearised about a hold at position y_hold (the piston at rest there, the
chambers at their rest pressures, the poppets closed): A = ∂f/∂x by central differences of
rig.derivatives, which at the kinks (the poppet's flow at σ = 0, the LuGre |v| at v = 0) takes the
mean of the two one-sided slopes, the describing function of a small symmetric oscillation. The
poppet's flow is then corrected to the describing function of an oscillation that keeps the chamber's
pressure (balanced_flow_gain): the supply side's slope is about twice the exhaust side's, so an
opening that oscillates about the hold settles at a bias with zero mean flow, and its first harmonic
is 8–10 % below the mean slope. Two friction regimes bracket the hold:

    sticking   the LuGre bristles at v = 0, z = 0: a spring σ0 with damping σ1 + σ2 (presliding)
    sliding    the bristles saturated: only the viscous σ2 (σ0 = σ1 = 0), a free mass

Inside the layer the law is linear: u_k = −(K/δ)·S_k with S = c1·e + ė, K = w/q1 at the hold
(smc.bound with y = ym = r = y_hold, v = vm = 0). Over a step the commands are held (ZOH); the loop
delay D = coupling (0 Gauss-Seidel, 1 Jacobi) + τ/h steps (q whole, f a fraction) splits the step as
the plant does: u_(k−q−1) over the first f·h, u_(k−q) after. Each piece's input matrix is exact (a
block matrix exponential). The sampled loop is stable while the spectral radius of its one-step map is
below 1 (leaving out the modes that no command moves: x − z when sticking, z when sliding, λ = 1
exactly): δ_min is the least δ for which it is, found by bisection on log δ.

The equivalent lag T_a = δ_min/(b·K) as h → 0, with b = 1000·κ/M (y in mm), is what the valve adds; the
idealised plant has T_a = 0 and δ_min = b·K·h/(g·h)_crit (theory.py).

Which limit a run sees (theory_for): where the *sticking* loop is stable the bristles can hold the
piston at rest, and a cycle can still live at a finite amplitude, which the step's transient reaches:
harmonic balance (cycle_radius) replaces the two nonlinearities that a sliding cycle meets by their
describing functions at the critical mode's amplitude, LuGre's Coulomb and Stribeck force (an
equivalent damping, ≈ 4·F_c/(π·V)) and each valve's clipped pressure error (saturation_gain), and a
cycle exists at δ where some amplitude keeps the quasi-linear sampled loop at |λ| ≥ 1. If one exists
at δ_sticking (the least δ at which the bristles hold), δ_min is the largest δ with a cycle (δ_cycle,
the slow valve); if none does, the sliding loop's limit (the fast and baseline valves: their rings
while the piston slides towards the hold). The choice between the two is checked against the
measurement (docs/rig.md), the limits themselves are derived: no constant is fitted, and the amplitudes
scanned are multiples of the one at which the valves' bands saturate.
No FMU, no fmpy, no scipy.integrate: the physics is fmu_src's.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq
from threadpoolctl import threadpool_limits

from ...cosim import vector
from ...errors import NoBoundaryError
from ...fmu_src import rig, smc
from . import theory
from .loop import RIG, loop

REGIMES = ("sticking", "sliding")
N_STATE = 9


@dataclass(frozen=True)
class Linear:
    """x' = A·x + B·u about the hold, y [mm] = 1000·x[0] + ..., S = C·x (the surface's plant part)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    bK: float  # b·K: the layer loop's gain per unit of 1/δ, [mm/s² per (mm/s)] · [mm/s]
    K: float


def hold_point(p: rig.RigParams, y_hold: float, y_offset: float = 0.0):
    """The state at rest at the measured position y_hold [mm], rest pressures, poppets closed."""
    d = rig.derived(p)
    x = p.x0 + (y_hold - y_offset) / 1000.0
    return np.array([x, 0.0, d.p1_rest, p.p2_rest, 0.0, 0.0, 0.0, 0.0, 0.0])


def balanced_flow_gain(ratio: float) -> float:
    """The describing function of the kinked flow f(σ) = k₊·σ (σ > 0), k₋·σ (σ < 0), ratio = k₊/k₋, for
    σ = b + a·sin θ with the bias b that makes the mean flow zero (a held chamber pressure), relative to
    the mean slope (k₊ + k₋)/2. With b = a·sin φ the open side spans π + 2φ: zero mean flow is
    (ratio − 1)·(sin φ·(π + 2φ) + 2·cos φ) = −2π·sin φ, and the first harmonic is
    k₋·(1 + (ratio − 1)·H/π), H = (π + 2φ)/2 + sin φ·cos φ. 1 for ratio = 1."""
    if abs(ratio - 1.0) < 1e-12:
        return 1.0

    def mean_flow(phi):
        return (ratio - 1.0) * (math.sin(phi) * (math.pi + 2.0 * phi) + 2.0 * math.cos(phi)) + 2.0 * math.pi * math.sin(phi)
    phi = brentq(mean_flow, -math.pi / 2.0, math.pi / 2.0, xtol=1e-14)
    H = (math.pi + 2.0 * phi) / 2.0 + math.sin(phi) * math.cos(phi)
    return 2.0 * (1.0 + (ratio - 1.0) * H / math.pi) / (1.0 + ratio)


def linearise(p: rig.RigParams, c: smc.ControllerParams, y_hold: float, regime: str = "sticking",
              y_offset: float = 0.0, K: float | None = None) -> Linear:
    """The rig about a hold at y_hold [mm] in a friction regime (module docstring), with u as input; K
    the law's gain w/q1 (default: at rest at the hold with r = ym = y_hold)."""
    if regime not in REGIMES:
        raise ValueError(f"regime must be one of {', '.join(REGIMES)}, got {regime!r}")
    if regime == "sliding":
        p = p._replace(sigma0=0.0, sigma1=0.0)
    d = rig.derived(p)
    x0 = hold_point(p, y_hold, y_offset)
    pc0 = np.array(rig.commands(0.0, p, d))
    scale = np.array([1e-6, 1e-4, 10.0, 10.0, 1e-9, 1e-4, 1e-2, 1e-4, 1e-2])

    def f(x, pc):
        return np.array(rig.derivatives(tuple(x), pc[0], pc[1], p, d))
    A = np.empty((N_STATE, N_STATE))
    for j in range(N_STATE):
        dx = np.zeros(N_STATE)
        dx[j] = scale[j]
        A[:, j] = (f(x0 + dx, pc0) - f(x0 - dx, pc0)) / (2 * scale[j])
    dpc = np.array([p.kappa / (2.0 * d.A1), -p.kappa / (2.0 * d.A2)])  # ∂(p_c1, p_c2)/∂u, unclipped
    Bp = np.empty((N_STATE, 2))
    for j in range(2):
        e = np.zeros(2)
        e[j] = 10.0
        Bp[:, j] = (f(x0, pc0 + e) - f(x0, pc0 - e)) / 20.0
    B = Bp @ dpc
    for row, col, pressure in ((2, 5, x0[2]), (3, 7, x0[3])):  # ∂ṗ_i/∂σ_i: the balanced flow's gain
        eps = 1e-6
        ratio = rig.mass_flow(eps, pressure, p) / rig.mass_flow(-eps, pressure, p) * -1.0
        A[row, col] *= balanced_flow_gain(ratio)
    C = np.zeros(N_STATE)
    C[0], C[1] = 1000.0 * c.c1, 1000.0  # S = c1·y + ẏ − (the reference's part), y, ẏ in mm
    if K is None:
        K = smc.bound(y_hold, 0.0, y_hold, y_hold, 0.0, 0.0, c) / c.q1
    return Linear(A, B, C, 1000.0 * p.kappa / p.M0 * K, K)


def _hold(A, B, t):
    """(exp(A·t), ∫₀ᵗ exp(A·s)·B ds): the state map and the held input's over t, from one block matrix
    exponential of [[A, B], [0, 0]]·t."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B
    E = expm(M * t)
    return E[:n, :n], E[:n, n]


def _pieces(A, B, h, f):
    """(Φ, Γ_early, Γ_late) over one step: Γ_early the input over the first f·h (the older command),
    Γ_late over the rest, exact: one block matrix exponential over h when f = 0, else one over each part
    (Φ = Φ_late·Φ_early, Γ_early carried over the rest by Φ_late)."""
    if f == 0.0:
        Phi, G = _hold(A, B, h)
        return Phi, np.zeros_like(G), G
    P1, G1 = _hold(A, B, f * h)
    P2, G2 = _hold(A, B, (1.0 - f) * h)
    return P2 @ P1, P2 @ G1, G2


class SampledLoop:
    """The sampled layer loop of a linearised rig at step h with a loop delay of delay_steps: its
    one-step map for any δ (the state x_k beside the commands still to apply)."""

    def __init__(self, lin: Linear, h: float, delay_steps: float = 0.0):
        q = math.floor(delay_steps + 1e-9)
        f = delay_steps - q
        self.lin, self.q, self.f = lin, q, (0.0 if f < 1e-9 else f)
        self.Phi, self.G_early, self.G_late = _pieces(lin.A, lin.B, h, self.f)

    def step_map(self, delta: float) -> np.ndarray:
        """x_(k+1) = Φ·x_k + Γ_early·u_(k−q−1) + Γ_late·u_(k−q), u_k = −(K/δ)·C·x_k; the stored commands
        are u_(k−q−1) ... u_(k−1) (u_(k−q) is u_k itself when q = 0)."""
        n, q = N_STATE, self.q
        gain = -self.lin.K / delta * self.lin.C
        m = q + 1
        T = np.zeros((n + m, n + m))
        T[:n, :n] = self.Phi
        T[:n, n] = self.G_early
        if q == 0:
            T[:n, :n] += np.outer(self.G_late, gain)
        else:
            T[:n, n + 1] = self.G_late
        for i in range(m - 1):  # the stored commands move on: u_(k−q) ... u_k
            T[n + i, n + i + 1] = 1.0
        T[n + m - 1, :n] = gain
        return T

    def radius(self, delta: float) -> float:
        """The largest |λ| of the one-step map, leaving out the conserved modes that no command moves: λ = 1
        to 1e-9 (sticking: x − z, since both integrate v; sliding: z, which no force depends on)."""
        T = self.step_map(delta)
        if not np.isfinite(T).all():  # e.g. c1 = 1e308: the loop has left the floats
            raise NoBoundaryError(f"the linear rig loop's one-step map is not finite at δ = {delta:.4g}: no "
                                  f"boundary layer can be computed for these parameters (c1, the bound K or a rig "
                                  f"parameter overflows)")
        lam = np.linalg.eigvals(T)
        return float(np.max(np.abs(lam[np.abs(lam - 1.0) > 1e-9])))

    def stable(self, delta: float) -> bool:
        return self.radius(delta) < 1.0


SCAN_RATIO = 1.05  # the grid of δ scanned down from the top before the bisection


def delta_min(lin: Linear, h: float, delay_steps: float = 0.0, rel_tol: float = 1e-3) -> float:
    """The least δ above which the sampled layer loop is stable at every δ: the grid δ_top/1.05^i is scanned
    down from δ_top = b·K·(1 s + 10·h) (a gain of under 1/s) to its first unstable point, then bisected on
    log δ. (The stable set need not be one interval: below δ_min it may hold islands, which a run whose
    gain moves through them would leave; δ_min is the boundary of the set a run can rely on.)"""
    loop = SampledLoop(lin, h, delay_steps)
    hi = lin.bK * (1.0 + 10.0 * h)
    if not loop.stable(hi):
        raise NoBoundaryError(f"the linear rig loop at h = {h:g} s is unstable even at a layer gain below 1/s "
                              f"(δ = {hi:.4g}), so no boundary layer stops its limit cycle: the rig's "
                              f"parameters (valve, chambers, friction) leave the layer law no stable gain")
    lo = hi / SCAN_RATIO
    floor_ = lin.bK * h * 1e-3
    while loop.stable(lo):
        hi, lo = lo, lo / SCAN_RATIO
        if lo < floor_:
            return 0.0
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if loop.stable(mid) else (mid, hi)
    return hi


def equivalent_lag(lin: Linear, h_small: float = 1e-6, delay_steps: float = 0.0) -> float:
    """T_a = δ_min/(b·K) at a step far below the valve's time scale [s]."""
    return delta_min(lin, h_small, delay_steps) / lin.bK


def saturation_gain(r: float) -> float:
    """The describing function of clip(x, −1, 1) for x = r·sin θ: 1 for r ≤ 1, else
    (2/π)·(asin(1/r) + √(1 − 1/r²)/r)."""
    r = abs(r)
    if r <= 1.0:
        return 1.0
    q = 1.0 / r
    return 2.0 / math.pi * (math.asin(q) + q * math.sqrt(1.0 - q * q))


def friction_damping(p: rig.RigParams, V: float, n: int = 400) -> float:
    """The describing function [N·s/m] of LuGre's steady force less its viscous σ2·v for v = V·sin θ (the
    bristles at their steady state, rig.lugre): 4·F_c/(π·V) for V ≫ v_s, more with Stribeck's rise. The
    forces by cosim/vector.c's loop over fmu_src/c's LuGre, else by rig.lugre in Python (the same values)."""
    theta = (np.arange(n) + 0.5) * 2.0 * math.pi / n
    velocity = V * np.sin(theta)
    force = vector.steady_friction_block(p, velocity)
    if force is None:
        force = np.array([rig.lugre(v, math.copysign(rig.steady_friction(rig.stribeck(v, p), p), v) / p.sigma0, p)[1]
                          - p.sigma2 * v for v in velocity])
    return 2.0 * float(np.mean(force * np.sin(theta))) / V


def _critical_mode(T: np.ndarray):
    """The oscillatory eigenpair of largest |λ| of a one-step map (the limit cycle's candidate)."""
    if not np.isfinite(T).all():
        raise NoBoundaryError("the rig's harmonic balance met a one-step map that is not finite: no cycle "
                              "boundary can be computed for these parameters")
    lam, vec = np.linalg.eig(T)
    idx = np.where((np.abs(lam - 1.0) > 1e-9) & (np.abs(np.angle(lam)) > 1e-6))[0]
    if idx.size == 0:
        return 0.0, None
    i = idx[np.argmax(np.abs(lam[idx]))]
    return lam[i], vec[:N_STATE, i]


def _describing(lin: Linear, p: rig.RigParams, x: np.ndarray, delta: float) -> Linear:
    """The sliding loop with the describing functions at the mode x (scaled to its amplitude): friction's
    damping at the velocity amplitude |x[1]|, each valve's band at its pressure error's amplitude."""
    d = rig.derived(p)
    u = -lin.K / delta * (lin.C @ x)
    errors = (abs(p.kappa / (2.0 * d.A1) * u - x[2]), abs(-p.kappa / (2.0 * d.A2) * u - x[3]))
    A, B = lin.A.copy(), lin.B.copy()
    A[1, 1] -= friction_damping(p, max(abs(x[1]), 1e-12)) / p.M0
    for row, col, err in ((6, 2, errors[0]), (8, 3, errors[1])):  # σ̈_i's input ω²·clip((p_ci − p_i)/Δp)
        g = saturation_gain(err / p.dp_band)
        A[row, col] *= g
        B[row] *= g
    return Linear(A, B, lin.C, lin.bK, lin.K)


def cycle_radius(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float, amplitude: float,
                 iterations: int = 12) -> tuple[float, float]:
    """(|λ|, ω [rad/s]) of the critical mode of the sampled sliding loop (lin) made quasi-linear at a cycle of
    |S| = amplitude [mm/s] (harmonic balance, the module docstring): a fixed point on the mode's shape,
    from the linear loop's. |λ| ≥ 1: a cycle of that amplitude keeps or grows."""
    lam, x = _critical_mode(SampledLoop(lin, h, delay_steps).step_map(delta))
    for _ in range(iterations):
        if x is None:
            return 0.0, 0.0
        x = x * (amplitude / abs(lin.C @ x))
        new, x = _critical_mode(SampledLoop(_describing(lin, p, x, delta), h, delay_steps).step_map(delta))
        done = abs(abs(new) - abs(lam)) < 1e-7
        lam = new
        if done:
            break
    return float(abs(lam)), float(abs(np.angle(lam)) / h)


def band_amplitude(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float) -> float:
    """The |S| [mm/s] at which the linear loop's critical mode drives a valve's pressure error to its band."""
    _, x = _critical_mode(SampledLoop(lin, h, delay_steps).step_map(delta))
    if x is None:
        return math.nan
    x = x / abs(lin.C @ x)
    d = rig.derived(p)
    u = -lin.K / delta * (lin.C @ x)
    err = max(abs(p.kappa / (2.0 * d.A1) * u - x[2]), abs(-p.kappa / (2.0 * d.A2) * u - x[3]))
    return p.dp_band / err


CYCLE_AMPLITUDES = np.geomspace(0.3, 30.0, 13)  # × band_amplitude: from linear to deep in saturation


def cycle_exists(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, delta: float) -> bool:
    """Whether some cycle amplitude (CYCLE_AMPLITUDES × band_amplitude) keeps the quasi-linear loop at |λ| ≥ 1."""
    a0 = band_amplitude(lin, p, h, delay_steps, delta)
    if not math.isfinite(a0):
        return False
    return any(cycle_radius(lin, p, h, delay_steps, delta, a0 * k)[0] >= 1.0 for k in CYCLE_AMPLITUDES)


def delta_min_cycle(lin: Linear, p: rig.RigParams, h: float, delay_steps: float, lo: float, hi: float,
                    rel_tol: float = 5e-3) -> float:
    """The largest δ in [lo, hi] at which a finite-amplitude cycle exists (cycle_exists), by bisection on
    log δ; lo when none exists at lo, hi when one exists at hi."""
    if not cycle_exists(lin, p, h, delay_steps, lo):
        return lo
    if cycle_exists(lin, p, h, delay_steps, hi):
        return hi
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if cycle_exists(lin, p, h, delay_steps, mid) else (lo, mid)
    return hi


def _orbit(phi, am1: float, bm: float, r, state) -> tuple[np.ndarray, np.ndarray]:
    """(ym, vm) of the reference model before each step, r[k] held over step k (smc.reference_step), from
    state = [ym, vm], advanced past the last step: cosim/vector.c's loop, else the same one in Python."""
    fast = vector.reference_orbit(phi, am1, bm, r, state)
    if fast is not None:
        return fast
    ym, vm = np.empty(len(r)), np.empty(len(r))
    y, v = state
    for k, rk in enumerate(r.tolist()):
        ym[k], vm[k] = y, v
        y, v = smc.reference_step(y, v, rk, phi, am1, bm)
    state[:] = [y, v]
    return ym, vm


def worst_instant(lp, window, grid: float):
    """(t, ym, piece, K) where b·K is largest over the window (the first such), on the reference orbit
    (y = ym, v = vm, e = 0) sampled every `grid` seconds from the loop's start, the reference advanced
    exactly (smc) with the parameters of the piece in force at each sample; the bound smc.bound over each
    piece's samples as one array."""
    n = int(math.floor((lp.t1 - lp.t0) / grid + 1e-9))
    t = lp.t0 + np.arange(n + 1) * grid
    r = np.asarray(lp.r_block(t), dtype=float)
    which = np.full(n + 1, len(lp.pieces) - 1)  # the first piece with start <= t < end, else the last
    for i in reversed(range(len(lp.pieces))):
        which[(lp.pieces[i].start <= t) & (t < lp.pieces[i].end)] = i
    bK, K, ym = np.full(n + 1, -1.0), np.empty(n + 1), np.empty(n + 1)
    state = [lp.x0[2], lp.x0[3]]
    edges = [0, *(np.flatnonzero(np.diff(which)) + 1).tolist(), n + 1]
    for a, b in zip(edges[:-1], edges[1:]):  # runs of samples in one piece
        piece = lp.pieces[which[a]]
        c, p = piece.controller, piece.plant
        phi = smc.transition_matrix(c.am1, c.am2, grid)
        ym[a:b], vm = _orbit(phi, c.am1, c.bm, r[a:b], state)
        K[a:b] = smc.bound(ym[a:b], vm, r[a:b], ym[a:b], vm, 0.0, c) / c.q1
        bK[a:b] = 1000.0 * p.kappa / p.M0 * K[a:b]
    inside = np.flatnonzero(t >= window[0] - 1e-12)
    if inside.size == 0:
        return None
    k = int(inside[np.argmax(bK[inside])])
    return float(t[k]), float(ym[k]), lp.pieces[which[k]], float(K[k])


def single_threaded(function):
    """function with its BLAS and LAPACK calls on one thread: the rig's matrices are 10×10, where the pools'
    threads (numpy's and scipy's, each its own) only wake and spin against each other, 5–10× slower."""
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with threadpool_limits(1, "blas"):
            return function(*args, **kwargs)
    return wrapper


@single_threaded
def theory_for(scenario, h: float | None = None, coupling: str | None = None, dead_time=None) -> dict:
    """The rig's δ_min for a validated scenario with a PneumaticRig, at the window's instant of largest b·K
    with the loop delay D (the coupling's plus τ/h): δ_cycle where a finite-amplitude cycle of the sliding
    loop (harmonic balance) exists at the sticking loop's limit, else the sliding loop's δ_min(h, D) (the
    module docstring). `regime` says which binds ("cycle" or "sliding"); delta_min_sliding,
    delta_min_sticking and delta_min_cycle (0 where not computed) are given beside (docs/rig.md compares
    them with the measurement).
    The same keys as theory.theory_for, delta_min_model equal to delta_min (there is no time-varying
    model of the rig), and T_a, the equivalent lag of the sliding loop."""
    m = scenario.master
    h = m.step if h is None else h
    coupling = theory.coupling_of(coupling or m.algorithm)
    lp = loop(scenario, RIG)
    tau = lp.dead_time if dead_time is None else dead_time
    transient = scenario.metrics.transient if scenario.metrics is not None else 0.0
    window = (m.start_time + transient, m.stop_time)
    t, ym, piece, K = worst_instant(lp, window, min(h, 1e-3))
    D = theory.delay_of(coupling, h, tau)
    found = {regime: linearise(piece.plant, piece.controller, ym, regime, lp.x0[0], K) for regime in REGIMES}
    lin = found["sliding"]
    limits = {regime: delta_min(found[regime], h, D) for regime in REGIMES}
    held = limits["sticking"] or lin.bK * h * 1e-3  # 0: the bristles hold at every δ down to delta_min's floor
    cycle = delta_min_cycle(lin, piece.plant, h, D, held, limits["sliding"]) if held < limits["sliding"] else 0.0
    regime = "cycle" if cycle > held else "sliding"
    delta = cycle if regime == "cycle" else limits["sliding"]
    p, c = piece.plant, piece.controller
    return {"delta_min": delta, "delta_min_model": delta, "h": h, "coupling": coupling, "window": window,
            "dead_time": tau, "t_worst": t, "ym_worst": ym, "bK_worst": lin.bK, "regime": regime,
            "delta_min_sliding": limits["sliding"], "delta_min_sticking": limits["sticking"],
            "delta_min_cycle": cycle, "T_a": equivalent_lag(lin), "static_error_per_delta": static_error(1.0, K, p, c)}


def static_error(delta: float, K: float, p: rig.RigParams, c: smc.ControllerParams) -> float:
    """|e| [mm] at which the layer law's force κ·K·|S|/δ, with S = c1·e at rest, just holds the Coulomb
    friction F_c: δ·F_c/(κ·K·c1). A held piston settles within it (it sticks once the force is below F_s)."""
    return delta * p.F_c / (p.kappa * K * c.c1)


def layer_warning(scenario) -> str | None:
    """A warning when the controller's δ lies below the rig's linear δ_min at the scenario's step (the
    valve's limit, or the sampling's where that is larger), or when no δ is stable: the loop will keep a limit cycle."""
    lp = loop(scenario, RIG)
    if any(pc.controller.law != smc.LAW_SAT for pc in lp.pieces):
        return None
    try:
        th = theory_for(scenario)
    except NoBoundaryError as exc:
        return f"{exc} (docs/theory.md, the rig)"
    delta = min(pc.controller.delta for pc in lp.pieces)
    if delta >= th["delta_min"]:
        return None
    ideal = th["bK_worst"] * th["h"] / theory.critical_gain(0.0, th["coupling"])
    limit = "the valve's" if th["delta_min"] > 1.5 * ideal else "the sampling's"
    return (f"delta = {delta:g} lies below the rig's delta_min = {th['delta_min']:.4g} mm/s at h = {th['h']:g} s "
            f"({limit} limit: valve lag T_a = {1e3 * th['T_a']:.3g} ms, b*K = {th['bK_worst']:.4g} at t = "
            f"{th['t_worst']:.3g} s; the sampling alone would need {ideal:.4g}): the loop will keep a limit "
            f"cycle (docs/theory.md, the rig)")
