"""The sign law's quasi-sliding band (Theorem 3.1 sampled): max |S| and max |e| after the transient.

Without a boundary layer u = −(w/q1)·sign(S_j) is held over each step, so S moves by about
Δ_k = h·b_k·K_k·(1 + c1·h/2) per step towards and across 0 and never settles (docs/theory.md §11):

    simple band   |S| <= (1 + D)·max_k Δ_k          D = the feedback delay in steps (coupling + τ/h)

(after S crosses 0 the held command keeps pushing for D more steps). The model band runs the
time-varying recursion of theory.surface_model with the sign law and the bound's own dependence on ė
(deadtime.recursion): it gives max |S| and max |e| over the window, valid while the band in ė stays
below |ẏm| (no velocity reversal inside the cycle).
"""
from __future__ import annotations

import numpy as np

from . import theory


def simple_band(s: theory.Samples, h: float, coupling: str, window, dead_time=0.0) -> float:
    """(1 + D)·max over the window of h·b·K·(1 + c1·h/2): the relay's bound on |S|."""
    w = theory._window(s, window)
    D = theory.delay_of(coupling, h, dead_time)
    return float((1.0 + D) * h * np.max(s.bK[w] * (1.0 + 0.5 * s.c1[w] * h)))


def model_band(s: theory.Samples, h: float, coupling: str, window, dead_time=0.0) -> dict:
    """max |S| and max |e| over the window of the sign-law recursion along the trajectory."""
    S, e = theory.model_run(s, 1.0, h, coupling, dead_time, sign_law=True)
    w = theory._window(s, window)
    return {"max_abs_S": float(np.max(np.abs(S[w]))), "max_abs_error": float(np.max(np.abs(e[w])))}


def model_error(s: theory.Samples, delta: float, h: float, coupling: str, window, dead_time=0.0) -> float:
    """max |e| over the window of the boundary-layer recursion at δ (the tracking error a design gets)."""
    _, e = theory.model_run(s, delta, h, coupling, dead_time)
    return float(np.max(np.abs(e[theory._window(s, window)])))
