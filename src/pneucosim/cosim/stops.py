"""How a run ends when an FMU asks to stop in step k (StopRequested from its do_step, the same for both
FMI versions: fmi/protocol.py), in both loops (cosim/master.py gives the rule, cosim/blocks.py calls
complete for the compiled loop).

The FMU did not complete step k (FMI 2.0: its fmi2LastSuccessfulTime is not t_k + h): the run ends
after step k - 1, stopped = {"instance", "time": t_k, "step": k}. It did (an FMI 3.0 FMU's
terminateSimulation always; the Reference FMU Stair does): the master completes step k for the whole
system with the calls the step has not made yet (finish_step), fetches the Integer and Boolean
outputs, the observers see step k + 1 as any other, and the run ends after it: stopped =
{"instance", "time": t_(k+1), "step": k + 1}. A later unit's failed call in the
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


def _called(unit, call: str, function, args, t: float, h: float) -> bool:
    """One prepared call (call: its name in fmi.protocol.LOOP_CALLS), checked as in the step (a failure
    raises); False when it was a do_step whose FMU asked to stop without completing the step."""
    try:
        status = function(*args)
        if status > 1:
            unit.fmu.fail(call, status, t, h)
    except StopRequested as later:
        return later.completed
    return True


def finish_step(units, jacobi: bool, stop: StopRequested, t: float, h: float) -> bool:
    """Complete the step (t, h) after stop.instance's do_step asked to stop but completed it, with the
    calls the step had left (units: master.Unit records in stepping order). Gauss-Seidel: that unit's
    get_reals, then every later unit as in the step (links, set_reals, do_step, get_reals); Jacobi
    (every input already set): every later unit's do_step, then every unit's get_reals. False when a
    later unit asked to stop without completing the step."""
    step = (ctypes.c_double(t), ctypes.c_double(h), 1)
    i = next(j for j, u in enumerate(units) if u.fmu.name == stop.instance)
    if jacobi:
        return all(_called(u, "do_step", u.do_step, (u.component, *step), t, h) for u in units[i + 1:]) \
            and all(_called(u, "get_reals", u.get_real, u.get_args, t, h) for u in units)
    if not _called(units[i], "get_reals", units[i].get_real, units[i].get_args, t, h):
        return False
    for u in units[i + 1:]:
        for dst, a, src, b in u.links:
            dst[a] = src[b]
        if not (_called(u, "set_reals", u.set_real, u.set_args, t, h)
                and _called(u, "do_step", u.do_step, (u.component, *step), t, h)
                and _called(u, "get_reals", u.get_real, u.get_args, t, h)):
            return False
    return True


def complete(ex, units, stop: StopRequested, show) -> bool:
    """End the run after step k = ex.k when stop.instance completed it: the step completed for the
    system (finish_step), show() shows step k + 1 to the observers (each loop its own way), and
    ex.stop(k + 1). False, with nothing shown, when the step was not completed by every unit."""
    k, grid = ex.k, ex.grid
    if not stop.completed:
        return False
    if not finish_step(units, ex.plan.scenario.master.algorithm == "jacobi", stop, grid.time(k), grid.step(k)):
        return False
    show()
    ex.stop(k + 1, stop.instance)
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
