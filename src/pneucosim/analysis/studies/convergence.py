"""Convergence of the co-simulation to the continuous-time reference as the step h shrinks.

For each h the scenario is co-simulated (runner.run, trace on a common output grid) and its plant.y is
compared with reference.solve at the same times: err(h) = max |y_cosim − y_ref|. The order is the
least-squares slope of log err against log h. The zero-order hold on u (and on r inside the
controller's exact reference step) makes the coupling first order, so the slope is 1 where g·h ≪ 1.
A step whose co-simulation fails (an FMU error, a divergence) is recorded with its one-line error and
a nan error, and the order is fitted over the others (nan with fewer than two).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...config import scenario as scenario_mod
from ...cosim import runner
from ...errors import ScenarioError, SimulationError, describe
from . import reference
from ..theory.numerics import fit_order


@dataclass(frozen=True)
class Convergence:
    """Steps h, errors max|Δy| (nan for a failed step), the fitted order, the figure path (None if not
    drawn) and the failed steps as (h, one-line error) pairs."""

    steps: tuple
    errors: tuple
    order: float
    figure: Path | None
    failed: tuple = ()


def check_steps(steps, interval=None) -> tuple[tuple, float]:
    """(sorted steps, output interval): every step must divide the interval (default the largest step)."""
    steps = tuple(sorted(float(h) for h in steps))
    interval = interval or steps[-1]
    for h in steps:
        ratio = interval / h
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ScenarioError(f"--steps: the output interval {interval:g} (the largest step) is not a multiple "
                                f"of h = {h:g}; use steps that divide the largest, e.g. 2e-3,1e-3,5e-4")
    return steps, interval


def cosim_y(s, h, interval, fmu_dir=None):
    """(t, y) of plant.y from a co-simulation at step h, recorded every `interval` (a multiple of h)."""
    check_steps([h], interval)
    plant = reference.loop(s, reference.plant_model(s)).plant_name
    trial = scenario_mod.with_values(s, {"master.step": h, "output.interval": interval,
                                         "output.variables": [f"{plant}.y"]})
    trace = runner.run(trial, None, trace=True, plot=False, fmu_dir=fmu_dir).trace
    return trace["time"], trace[f"{plant}.y"]


def convergence(s, steps, *, interval=None, png=None, fmu_dir=None, progress=False,
                **reference_options) -> Convergence:
    """Co-simulate s at every h in steps, compare plant.y with the continuous reference, fit the order.

    interval: the common output grid (default the largest step; every step must divide it).
    png: where to draw the log-log figure (nothing drawn when None). progress: a bar over the steps.
    """
    from ...progress import bar
    steps, interval = check_steps(steps, interval)
    errors, failed = [], []
    with bar(len(steps), "step", show=progress) as shown:
        for h in steps:
            shown.set_postfix_str(f"h = {h:g} s", refresh=False)
            try:
                t, y = cosim_y(s, h, interval, fmu_dir)
            except SimulationError as exc:  # this step fails, the others go on
                errors.append(float("nan"))
                failed.append((h, describe(exc)))
                continue
            finally:
                shown.update(1)
            ref = reference.solve(s, t, **reference_options)
            errors.append(float(np.max(np.abs(y - ref.y))))
    order = fit_order(steps, errors)
    figure = plot(steps, errors, order, png, s.name) if png else None
    return Convergence(steps, tuple(errors), order, figure, tuple(failed))


def plot(steps, errors, order, png, title="") -> Path:
    """Log-log figure of max|Δy| against h with the fitted line and a slope-1 guide (Agg backend)."""
    from ...figures import save, subplots

    steps, errors = np.asarray(steps), np.asarray(errors)
    ok = np.isfinite(errors) & (errors > 0)  # a failed step has no point
    steps, errors = steps[ok], errors[ok]
    fig, ax = subplots(figsize=(5.5, 4.0))
    ax.loglog(steps, errors, "o", label="max |y_cosim − y_ref|")
    if len(steps) >= 2:
        coef = np.polyfit(np.log(steps), np.log(errors), 1)
        ax.loglog(steps, np.exp(np.polyval(coef, np.log(steps))), "-", label=f"fit: order {order:.3f}")
    if len(steps):
        ax.loglog(steps, errors[-1] * steps / steps[-1], ":", color="gray", label="order 1")
    ax.set_xlabel("communication step h [s]")
    ax.set_ylabel("max |Δy| [mm]")
    ax.set_title(f"{title}: convergence to the continuous loop".strip(": "))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return save(fig, png, dpi=120)
