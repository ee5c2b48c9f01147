"""How a run ends when an FMU asks to stop in step k (StopRequested from its do_step, the same for both
FMI versions: fmi/protocol.py), in both loops (cosim/master.py gives the rule; Execution.stop_requested
keeps the run's stop state, called by the Python loop and by cosim/blocks.py for the compiled loop).

The FMU did not complete step k (FMI 2.0: its fmi2LastSuccessfulTime is not t_k + h): the run ends
after step k - 1, stopped = {"instance", "time": t_k, "step": k}. It did (an FMI 3.0 FMU's
terminateSimulation always; the Reference FMU Stair does): the master completes step k for the whole
system with the calls the step has not made yet (finish_step: the rest of the step's schedule after
that unit's DO_STEP, cosim/schedule.py), fetches the Integer and Boolean outputs, the observers see
step k + 1 as any other, and the run ends after it: stopped = {"instance", "time": t_(k+1), "step":
k + 1}. A later unit's failed call in the completion stays an error; a later unit that asks to stop
too ends the run at the same point when it completed the step as well, else after step k - 1 (its
outputs of t_(k+1) do not exist), named after the first.
"""
from __future__ import annotations

from ..errors import StopRequested
from .observer import overrides


def step_hooks(ex) -> tuple[list, list]:
    """The Python loop's per-step hooks (pre, post): the observers' overrides of pre_step and
    post_step, after the step the Integer and Boolean reads (Execution.fetch_discrete) first."""
    pre = [o.pre_step for o in ex.observers if overrides(o, "pre_step")]
    post = [o.post_step for o in ex.observers if overrides(o, "post_step")]
    return pre, ([ex.fetch_discrete] if ex.gets else []) + post


def finish_step(coupling, stop: StopRequested, t: float, h: float) -> bool:
    """Complete the step (t, h) after stop.instance's do_step asked to stop but completed it: the calls
    of the schedule after that do_step (coupling: schedule.Coupling), each checked as in the step (a
    failure raises). Gauss-Seidel: that unit's get_reals, then every later unit's set_reals, do_step
    and get_reals; Jacobi (every input already set): every later unit's do_step, then every unit's
    get_reals. False when a later unit asked to stop without completing the step."""
    coupling.at(t, h)
    for links, function, args, fmu, call in coupling.after(stop.instance):
        for dst, i, src, j in links:
            dst[i] = src[j]
        try:
            status = function(*args)
            if status > 1:
                fmu.fail(call, status, t, h)
        except StopRequested as later:
            if not later.completed:
                return False
    return True
