"""The closed loop written directly with the fmu_src functions, without FMI or the master.

This is the oracle the co-simulation is compared against. It restates the timing contract in the
plainest form, t_k = k·h, for the three couplings:

    "none"         (Gauss-Seidel [controller, plant])  u on [t_k, t_k+h) = law(y_k, v_k, r_k, ym_k)
    "delay"        (Jacobi)                            u on [t_k, t_k+h) = law(y_(k-1), ..., r_(k-1), ym_(k-1))
    "plant-first"  (Gauss-Seidel [plant, controller])  u on [t_k, t_k+h) = law(y_k, v_k, r_(k-1), ym_(k-1))

The command before the first sample is 0. In plant-first order the controller's doStep(t_(k-1))
already sees the plant's outputs at t_k: the feedback path has no delay, only r and the reference
model are one step late.
"""
import math

from pneucosim.fmu_src import cylinder, smc


def closed_loop(h, n, coupling, cyl=cylinder.PAPER_CYLINDER, ctl=smc.PAPER_CONTROLLER, max_step=1e-4,
                r=lambda t: math.sin(0.5 * math.pi * t), y0=0.0, v0=0.0, changes=None):
    """Rows (t_(k+1), y_(k+1), u computed in step k) for k = 0..n-1.

    `changes` maps k -> (cyl, ctl), applied before step k (as a timed event is).
    """
    y, v, ym, vm, held = y0, v0, 0.0, 0.0, 0.0
    rows = []
    for k in range(n):
        if changes and k in changes:
            cyl, ctl = changes[k]
        t = k * h
        if coupling == "plant-first":
            y, v = cylinder.advance(t, y, v, held, h, max_step, cyl)
        u = smc.control(y, v, r(t), ym, vm, ctl)[0]
        ym, vm = smc.reference_step(ym, vm, r(t), smc.transition_matrix(ctl.am1, ctl.am2, h), ctl.am1, ctl.bm)
        if coupling != "plant-first":
            y, v = cylinder.advance(t, y, v, held if coupling == "delay" else u, h, max_step, cyl)
        held = u
        rows.append(((k + 1) * h, y, u))
    return rows
