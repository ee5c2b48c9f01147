"""δ_min(h) of the rig's sampled layer loop from its linearisation: valve, chamber compliance, mass,
friction, the sampled law and the loop delay, in one discrete-time state space.

The rig (fmu_src/rig.py) is linearised about a hold at position y_hold (the piston at rest there, the
chambers at their rest pressures, the poppets closed): A = ∂f/∂x by central differences of
rig.derivatives, which at the kinks (the poppet's flow at σ = 0, the LuGre |v| at v = 0) takes the
mean of the two one-sided slopes, the describing function of a small symmetric oscillation. Two
friction regimes bracket the hold:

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
No FMU, no fmpy, no scipy.integrate: the physics is fmu_src's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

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
    C = np.zeros(N_STATE)
    C[0], C[1] = 1000.0 * c.c1, 1000.0  # S = c1·y + ẏ − (the reference's part), y, ẏ in mm
    if K is None:
        K = smc.bound(y_hold, 0.0, y_hold, y_hold, 0.0, 0.0, c) / c.q1
    return Linear(A, B, C, 1000.0 * p.kappa / p.M0 * K, K)


def _pieces(A, B, h, f):
    """(Φ, Γ_early, Γ_late) over one step: Γ_early the input over the first f·h (the older command),
    Γ_late over the rest, exact through one block matrix exponential each."""
    n = A.shape[0]

    def gamma(t0, t1):  # ∫ from t0 to t1 of exp(A·(h − s))·B ds
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = A, B
        E = expm(M * (t1 - t0))
        return expm(A * (h - t1)) @ E[:n, n]
    return expm(A * h), gamma(0.0, f * h), gamma(f * h, h)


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


def worst_instant(lp, window, grid: float):
    """(t, ym, piece, K) where b·K is largest over the window, on the reference orbit (y = ym, v = vm,
    e = 0) sampled every `grid` seconds from the loop's start, the reference advanced exactly (smc)."""
    ym, vm = lp.x0[2], lp.x0[3]
    best = (-1.0, None)
    n = int(math.floor((lp.t1 - lp.t0) / grid + 1e-9))
    phi_key = phi = None
    for k in range(n + 1):
        t = lp.t0 + k * grid
        piece = next(pc for pc in lp.pieces if pc.start <= t < pc.end or pc is lp.pieces[-1])
        c, p = piece.controller, piece.plant
        r = lp.r(t)
        if t >= window[0] - 1e-12:
            K = smc.bound(ym, vm, r, ym, vm, 0.0, c) / c.q1
            bK = 1000.0 * p.kappa / p.M0 * K
            if bK > best[0]:
                best = (bK, (t, ym, piece, K))
        if (c.am1, c.am2) != phi_key:
            phi_key, phi = (c.am1, c.am2), smc.transition_matrix(c.am1, c.am2, grid)
        ym, vm = smc.reference_step(ym, vm, r, phi, c.am1, c.bm)
    return best[1]


def theory_for(scenario, h: float | None = None, coupling: str | None = None, dead_time=None) -> dict:
    """The linear rig loop's δ_min for a validated scenario with a PneumaticRig: at the window's instant of
    largest b·K, the sliding regime's δ_min(h, D) (D: the coupling's delay plus τ/h). A limit cycle needs
    the piston to slide: the sticking regime's linearisation at v = 0 drops LuGre's σ0·|v|·z/g, which
    damps the bristles as soon as they move, so its own limit (delta_min_sticking, given beside) is not
    what a run observes (docs/rig.md compares both with the measurement).
    The same keys as theory.theory_for, delta_min_model equal to delta_min (there is no time-varying
    model of the rig), and T_a, the equivalent lag of the binding regime."""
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
    delta = delta_min(lin, h, D)
    p, c = piece.plant, piece.controller
    return {"delta_min": delta, "delta_min_model": delta, "h": h, "coupling": coupling, "window": window,
            "dead_time": tau, "t_worst": t, "ym_worst": ym, "bK_worst": lin.bK, "regime": "sliding",
            "delta_min_sticking": delta_min(found["sticking"], h, D), "T_a": equivalent_lag(lin),
            "static_error_per_delta": static_error(1.0, K, p, c)}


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
