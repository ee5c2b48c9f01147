"""The sampling-aware laws as linear sampled loops: stability bands in ρ = b/b̂ and the error constant.

In normalised commands v = h·b̂·u the plant moves S over one held step by (docs/theory.md §13)

    S_(k+1) = S_k + ρ·v̄_k + Ψ_k,      v̄_k = f·v_(k−q−1) + (1 − f)·v_(k−q)      (true delay D = q + f)

and the controller, assuming a delay D̂ = q̂ + f̂ (its loop_delay), computes

    p_k = f̂·v_(k−q̂−1) + v_(k−q̂) + ... + v_(k−1)
    implicit     v_k = −S_k − p_k                                  (inside the bound)
    equivalent   ψ_k = ψ_(k−1) + λ·(S_k − S_(k−1) − (f̂·v_(k−q̂−2) + (1 − f̂)·v_(k−q̂−1)) − ψ_(k−1))
                 v_k = −S_k − (D̂ + 1)·ψ_k − p_k

step_matrix writes that map out on the state (S_k, S_(k−1), ψ_(k−1), v_(k−1), ..., v_(k−m)); the loop is
stable iff its spectral radius is < 1 (stable_band scans ρ). With Ψ a ramp of slope Δ per step the
equivalent law leaves S_k → κ·Δ, κ = −C·(I − A)^(−2)·B (error_constant): the one-step-delayed estimate lags
the drift of the disturbance (x_k = a + b·k gives a = −(I − A)^(−1)·b). Along perfect tracking Ψ_k = h·φ(t_k),
φ = −ÿm + (gain·d − F)/M. With ρ_k varying (M(y)) the loop is at rest, S constant, when v_k = −Ψ_k/ρ_k, the
equivalent command: what the loop lags is the drift of ψ*_k = Ψ_k/ρ_k, and a frozen-ρ ramp of ψ* leaves
S = κ·ρ·Δψ*. So S ≈ κ·ρ·h²·d(φ/ρ)/dt (κ·h²·φ̇ at constant ρ) and e, S low-passed by 1/c1, is O(h²):
predict_error gives max |e| ≈ C·h². numpy only.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import NoBoundaryError
from ...fmu_src import cylinder, smc
from .loop import loop

MAX_SAMPLES = 10**8  # disturbance_samples walks the window in Python: more samples than this are a mistake

SPLIT_TOL = 1e-9


def _split(D):
    q = math.floor(D + SPLIT_TOL)
    f = D - q
    return q, (0.0 if f < SPLIT_TOL else f)


def step_matrix(law: str, rho: float, D: float, D_model: float | None = None, lam: float = 0.1):
    """(A, B, C): x_(k+1) = A·x_k + B·Ψ_k, S_k = C·x_k, for the law 'implicit' or 'equivalent'."""
    D_model = D if D_model is None else D_model
    q, f = _split(D)
    qm, fm = _split(D_model)
    m = max(q + 1, qm + 2, 1)
    n = 3 + m  # S_k, S_(k−1), ψ_(k−1), v_(k−1) ... v_(k−m)
    A, B = np.zeros((n, n)), np.zeros(n)

    def v_past(x, i):  # v_(k−i) from the state, i >= 1
        return x[2 + i]

    for j in range(n):
        x = np.zeros(n)
        x[j] = 1.0
        S, S_prev, psi = x[0], x[1], x[2]
        pend = fm * v_past(x, qm + 1) + sum(v_past(x, i) for i in range(1, qm + 1))
        if law == "implicit":  # no estimate: ψ and S_(k−1) are dead states (eigenvalue 0)
            psi_new, v = 0.0, -S - pend
        else:
            applied = fm * v_past(x, qm + 2) + (1.0 - fm) * v_past(x, qm + 1)
            psi_new = psi + lam * (S - S_prev - applied - psi)
            v = -S - (D_model + 1.0) * psi_new - pend
        vs = [v] + [v_past(x, i) for i in range(1, m + 1)]  # v_k, v_(k−1), ...
        vbar = f * vs[q + 1] + (1.0 - f) * vs[q] if q + 1 < len(vs) else (1.0 - f) * vs[q]
        new = np.zeros(n)
        new[0], new[1], new[2] = S + rho * vbar, S, psi_new
        new[3:] = vs[:m]
        A[:, j] = new
    B[0] = 1.0
    C = np.zeros(n)
    C[0] = 1.0
    return A, B, C


def spectral_radius(law, rho, D, D_model=None, lam=0.1) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(step_matrix(law, rho, D, D_model, lam)[0]))))


def stable_band(law, D, D_model=None, lam=0.1, rhos=None):
    """The interval (lo, hi) of ρ in which the loop is stable, from a scan (None when nowhere stable)."""
    rhos = np.linspace(0.005, 4.0, 800) if rhos is None else rhos
    stable = np.array([spectral_radius(law, r, D, D_model, lam) < 1.0 for r in rhos])
    if not stable.any():
        return None
    idx = np.nonzero(stable)[0]
    return _refine(law, D, D_model, lam, rhos, idx[0], -1), _refine(law, D, D_model, lam, rhos, idx[-1], +1)


def _refine(law, D, D_model, lam, rhos, i, side):
    """The band edge next to the stable grid point i, by bisection (side −1: lower edge)."""
    inside = rhos[i]
    j = i + side
    if j < 0 or j >= len(rhos):
        return float(inside)
    outside = rhos[j]
    for _ in range(40):
        mid = 0.5 * (inside + outside)
        if spectral_radius(law, mid, D, D_model, lam) < 1.0:
            inside = mid
        else:
            outside = mid
    return float(0.5 * (inside + outside))


def error_constant(rho, D, D_model=None, lam=0.1) -> float:
    """κ: S_k → κ·Δ for a disturbance ramp Ψ_k = k·Δ under the equivalent law (stable loop)."""
    A, B, C = step_matrix("equivalent", rho, D, D_model, lam)
    inv = np.linalg.inv(np.eye(len(B)) - A)
    return float(-(C @ inv @ inv @ B))


def disturbance_samples(s, h):
    """(t, φ(t_k), ρ_k, c1, window start) along the reference trajectory of scenario s (perfect tracking)."""
    lp = loop(s)
    n = (lp.t1 - lp.t0) / h
    if not n <= MAX_SAMPLES:
        raise NoBoundaryError(f"the laws' analysis: the run from t = {lp.t0:g} to {lp.t1:g} s holds {n:.3g} steps "
                              f"of h = {h:g} s; it samples at most {MAX_SAMPLES:g}")
    n = int(round(n))
    ym, vm = lp.x0[2], lp.x0[3]
    ts, phis, rhos = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    for k in range(n + 1):
        t = lp.t0 + k * h
        piece = next((p for p in lp.pieces if p.start <= t < p.end), lp.pieces[-1])
        p, c = piece.plant, piece.controller
        r = lp.r(t)
        M = cylinder.mass(ym, p)
        acc_m = -c.am1 * ym - c.am2 * vm + c.bm * r
        ts[k] = t
        phis[k] = -acc_m + (p.gain * cylinder.disturbance(t, ym, p) - cylinder.friction(M, vm, p)) / M
        rhos[k] = (p.gain / M) / (c.gain_nominal / c.M_nominal)
        ym, vm = smc.reference_step(ym, vm, r, smc.transition_matrix(c.am1, c.am2, h), c.am1, c.bm)
    return ts, phis, rhos, lp.pieces[0].controller


def predict_error(s, h, D, window_start, D_model=None) -> dict:
    """The equivalent law's predicted max |S| and max |e| after window_start: S_k = κ(ρ_k)·ρ_k·(ψ*_k − ψ*_(k−1)),
    ψ* = h·φ/ρ, e the exact low-pass ė = −c1·e + S over each step; and C = max |e| / h²."""
    t, phi, rho, c = disturbance_samples(s, h)
    star = h * phi / rho
    kappas = {}
    S = np.zeros(len(t))
    for k in range(1, len(t)):
        key = round(float(rho[k]), 3)
        if key not in kappas:
            kappas[key] = error_constant(key, D, D_model, c.estimator_gain)
        S[k] = kappas[key] * rho[k] * (star[k] - star[k - 1])
    decay = math.exp(-c.c1 * h)
    gain = (1.0 - decay) / c.c1
    e = np.zeros(len(t))
    for k in range(len(t) - 1):
        e[k + 1] = decay * e[k] + gain * S[k]
    w = t >= window_start
    max_e = float(np.max(np.abs(e[w])))
    return {"predicted_max_abs_error": max_e, "predicted_S_drift": float(np.max(np.abs(S[w]))),
            "error_constant_C": max_e / h ** 2, "rho_range": (float(rho.min()), float(rho.max()))}


LAMBDAS = (1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.02)


def recommend(s) -> dict | None:
    """For a scenario whose controller uses the implicit or equivalent law: the loop delay it should
    predict over, the ρ = b/b̂ range along the reference trajectory, the stable band of the law at the
    scenario's estimator gain, the largest estimator gain whose band holds the range (equivalent), and a
    warning when the range leaves the band. None for the other laws."""
    lp = loop(s)
    c = lp.pieces[0].controller
    names = {smc.LAW_IMPLICIT: "implicit", smc.LAW_EQUIVALENT: "equivalent"}
    law = next((names[p.controller.law] for p in lp.pieces if p.controller.law in names), None)
    if law is None:
        return None
    h = s.master.step
    D = (1.0 if s.master.algorithm == "jacobi" else 0.0) + lp.dead_time / h
    given = dict(next(i for i in s.instances if i.name == lp.controller_name).parameters).get("loop_delay")
    D_model = D if given is None else float(given)
    _, _, rho, _ = disturbance_samples(s, h)
    lo, hi = float(rho.min()), float(rho.max())
    band = stable_band(law, D, D_model, c.estimator_gain)
    out = {"law": law, "loop_delay_recommended": D, "loop_delay": D_model, "rho_range": (lo, hi),
           "stable_band": band, "estimator_gain": c.estimator_gain}
    if law == "equivalent":
        fits = [lam for lam in LAMBDAS if (b := stable_band(law, D, D, lam)) and b[0] < lo and hi < b[1]]
        out["estimator_gain_recommended"] = fits[0] if fits else None
    if band is None or not (band[0] < lo and hi < band[1]):
        where = "no ρ" if band is None else f"only {band[0] if band[0] > 0.006 else 0:.3g} < ρ < {band[1]:.3g}"
        out["warning"] = (f"law {law}: b/b_hat ranges over [{lo:.3g}, {hi:.3g}] along the reference trajectory "
                          f"(M_nominal = {c.M_nominal:g}), but with loop_delay = {D_model:g} for a loop delay of "
                          f"{D:g} steps (estimator_gain = {c.estimator_gain:g}) the law is stable for {where}: "
                          "it will chatter (docs/theory.md §13)")
    return out
