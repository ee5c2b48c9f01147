"""How a run ends when an FMI 2.0 FMU asks to stop in step k (StopRequested, fmi/instance.py), in both
loops (cosim/master.py gives the rule, cosim/blocks.py calls finish_step for the compiled loop).

The FMU did not complete step k (its fmi2LastSuccessfulTime is not t_k + h): the run ends after step
k - 1, stopped = {"instance", "time": t_k, "step": k}. It did (the Reference FMU Stair does): the
master completes step k for the whole system with the calls the step has not made yet (finish_step),
fetches the Integer and Boolean outputs, the observers see step k + 1 as any other, and the run ends
after it: stopped = {"instance", "time": t_(k+1), "step": k + 1}. A later unit's failed call in the
completion stays an error; a later unit that asks to stop too ends the run at the same point when it
completed the step as well, else after step k - 1 (its outputs of t_(k+1) do not exist), named after
the first.
"""
from __future__ import annotations

import ctypes

from ..errors import StopRequested
from .observer import overrides


def step_hooks(ex) -> tuple[list, list]:
    """The Python loop's per-step hooks (pre, post): the observers' overrides of pre_step and
    post_step, after the step the Integer and Boolean reads (Execution.fetch_discrete) first."""
    pre = [o.pre_step for o in ex.observers if overrides(o, "pre_step")]
    post = [o.post_step for o in ex.observers if overrides(o, "post_step")]
    return pre, ([ex.fetch_discrete] if ex.gets else []) + post


def _called(unit, function: str, status: int, t: float, h: float) -> bool:
    """A call's status checked as in the step (fail raises a failure); False when it was an fmi2DoStep
    whose FMU asked to stop without completing the step."""
    if status > 1:
        try:
            unit.fmu.fail(function, status, t, h)
        except StopRequested as later:
            return later.completed
    return True


def finish_step(units, jacobi: bool, stop: StopRequested, t: float, h: float) -> bool:
    """Complete the step (t, h) after stop.instance's fmi2DoStep discarded it but completed it, with
    the calls the step had left (units: master.Unit records in stepping order). Gauss-Seidel: that
    unit's fmi2GetReal, then every later unit as in the step (links, fmi2SetReal, fmi2DoStep,
    fmi2GetReal); Jacobi (every input already set): every later unit's fmi2DoStep, then every unit's
    fmi2GetReal. False when a later unit asked to stop without completing the step."""
    ct, ch = ctypes.c_double(t), ctypes.c_double(h)
    i = next(j for j, u in enumerate(units) if u.fmu.name == stop.instance)
    if jacobi:
        return all(_called(u, "fmi2DoStep", u.do_step(u.component, ct, ch, 1), t, h) for u in units[i + 1:]) \
            and all(_called(u, "fmi2GetReal", u.get_real(*u.get_args), t, h) for u in units)
    if not _called(units[i], "fmi2GetReal", units[i].get_real(*units[i].get_args), t, h):
        return False
    for u in units[i + 1:]:
        for dst, a, src, b in u.links:
            dst[a] = src[b]
        if not (_called(u, "fmi2SetReal", u.set_real(*u.set_args), t, h)
                and _called(u, "fmi2DoStep", u.do_step(u.component, ct, ch, 1), t, h)
                and _called(u, "fmi2GetReal", u.get_real(*u.get_args), t, h)):
            return False
    return True


def complete(ex, units, stop: StopRequested, show) -> bool:
    """End the run after step k = ex.k when stop.instance completed it: the step completed for the
    system (finish_step), show() shows step k + 1 to the observers (each loop its own way), and
    ex.stop(k + 1). False, with nothing shown, when the step was not completed by every unit."""
    k, grid = ex.k, ex.grid
    if not stop.completed:
        return False
    ex.stop_requests.insert(0, (stop.instance, grid.time(k + 1)))
    if not finish_step(units, ex.plan.scenario.master.algorithm == "jacobi", stop, grid.time(k), grid.step(k)):
        return False
    show()
    ex.stop(k + 1)
    return True


def stopped(ex, units, stop: StopRequested):
    """Execution.run's end of a run in whose step ex.k an FMU asked to stop (see the module docstring).
    A completed step comes here from the Python loop only (the compiled loop's: cosim/blocks.py)."""
    k, grid = ex.k, ex.grid

    def show():
        for hook in step_hooks(ex)[1]:
            hook(ex, k + 1, grid.time(k + 1))
    if not complete(ex, units, stop, show):
        ex.stopped = {"instance": stop.instance, "time": grid.time(k), "step": k}
