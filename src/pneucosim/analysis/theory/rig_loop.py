"""The rig's sampled layer loop from its linearisation (rig.py's linear part): valve, chamber compliance,
mass, friction, the sampled law and the loop delay, in one discrete-time state space.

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

No FMU, no fmpy, no scipy.integrate: the physics is fmu_src's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from ...errors import NoBoundaryError
from ...fmu_src import rig, smc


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
    exponential of [[A, B], [0, 0]]·t; for a stack of A (…, n, n) and B (…, n), a stack of each."""
    n = A.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + 1, n + 1))
    M[..., :n, :n], M[..., :n, n] = A, B
    E = expm(M * t)
    return E[..., :n, :n], E[..., :n, n]


def _pieces(A, B, h, f):
    """(Φ, Γ_early, Γ_late) over one step: Γ_early the input over the first f·h (the older command),
    Γ_late over the rest, exact: one block matrix exponential over h when f = 0, else one over each part
    (Φ = Φ_late·Φ_early, Γ_early carried over the rest by Φ_late). Stacks as _hold."""
    if f == 0.0:
        Phi, G = _hold(A, B, h)
        return Phi, np.zeros_like(G), G
    P1, G1 = _hold(A, B, f * h)
    P2, G2 = _hold(A, B, (1.0 - f) * h)
    return P2 @ P1, (P2 @ G1[..., None])[..., 0], G2


class SampledLoop:
    """The sampled layer loop of a linearised rig at step h with a loop delay of delay_steps: its
    one-step map for any δ (the state x_k beside the commands still to apply). lin.A and lin.B may be
    stacks, (k, 9, 9) and (k, 9), of loops with the same C and K: then each map is a stack of k."""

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
        T = np.zeros(self.Phi.shape[:-2] + (n + m, n + m))
        T[..., :n, :n] = self.Phi
        T[..., :n, n] = self.G_early
        if q == 0:
            T[..., :n, :n] += self.G_late[..., :, None] * gain  # the outer product Γ_late·gain
        else:
            T[..., :n, n + 1] = self.G_late
        for i in range(m - 1):  # the stored commands move on: u_(k−q) ... u_k
            T[..., n + i, n + i + 1] = 1.0
        T[..., n + m - 1, :n] = gain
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
