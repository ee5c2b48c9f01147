"""The theory line over a sweep's (h, δ) heatmap: δ_min_theory(h) of the sweep's own scenario.

theory_line is the overlay that the API passes to sweep.heatmaps.sweep_heatmaps (the sweep package
itself knows nothing of the theory, so it does not import analysis).
"""
from __future__ import annotations

from typing import Callable

from ...config import scenario
from ...errors import ScenarioError
from ..theory import theory

COUPLING_LABELS = {"none": "no delay", "delay": "one-step delay"}


def theory_line(sweep, point: dict) -> tuple[Callable[[float], float], str] | None:
    """(h -> δ_min_theory(h), label) for an (h, δ) heatmap of the built-in loop, else None.

    The scenario of `point` gives the parameters, r, the metrics window and the coupling
    (theory.theory_for: gauss-seidel with the controller first = no delay; jacobi = one-step delay).
    """
    x, y = sweep.heatmap
    s = scenario.parse(sweep.scenario_raw(point), base_dir=sweep.base_dir)
    if x != "master.step" or s.metrics is None:
        return None
    inst, var = s.metrics.boundary
    if y not in (f"{inst}.{var}", f"fmus.{inst}.parameters.{var}"):
        return None
    try:
        coupling = theory.theory_for(s)["coupling"]
    except (ScenarioError, ValueError):  # not the built-in plant/controller loop: no theory line
        return None
    label = f"δ_min theory ({COUPLING_LABELS.get(coupling, coupling)})"
    return (lambda h: theory.theory_for(s, h=h)["delta_min"]), label
