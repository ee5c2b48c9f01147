"""The closed loop written directly with the fmu_src functions, without FMI or the master.

This is the oracle the co-simulation is compared against. It restates the timing contract in the
plainest form, t_k = k·h, for the three couplings:

    "none"         (Gauss-Seidel [controller, plant])  u on [t_k, t_k+h) = law(y_k, v_k, r_k, ym_k)
    "delay"        (Jacobi)                            u on [t_k, t_k+h) = law(y_(k-1), ..., r_(k-1), ym_(k-1))
    "plant-first"  (Gauss-Seidel [plant, controller])  u on [t_k, t_k+h) = law(y_k, v_k, r_(k-1), ym_(k-1))

The command before the first sample is 0. In plant-first order the controller's doStep(t_(k-1))
already sees the plant's outputs at t_k: the feedback path has no delay, only r and the reference
model are one step late.

Dead time τ = (m + f)·h (m whole steps, 0 <= f < 1) on top: the plant applies the input delivered in
step k − m − 1 on [t_k, t_k + f·h) and the one delivered in step k − m on [t_k + f·h, t_(k+1)) (0 before
the first). Written here from the step index, independently of the FMU's buffer of past inputs.
"""
import math

from pneucosim.fmu_src import cylinder, smc


def closed_loop(h, n, coupling, cyl=cylinder.PAPER_CYLINDER, ctl=smc.PAPER_CONTROLLER, max_step=1e-4,
                r=lambda t: math.sin(0.5 * math.pi * t), y0=0.0, v0=0.0, changes=None, dead_time=0.0):
    """Rows (t_(k+1), y_(k+1), u computed in step k) for k = 0..n-1.

    `changes` maps k -> (cyl, ctl), applied before step k (as a timed event is).
    """
    y, v, ym, vm, held = y0, v0, 0.0, 0.0, 0.0
    rows, delivered = [], []
    m = math.floor(dead_time / h + 1e-9)
    f = max(0.0, dead_time / h - m)
    f = 0.0 if f < 1e-9 else f

    def plant(t, y, v, u):
        delivered.append(u)
        if dead_time == 0.0:
            return cylinder.advance(t, y, v, u, h, max_step, cyl)
        k = len(delivered) - 1
        old = delivered[k - m - 1] if k - m - 1 >= 0 else 0.0
        new = delivered[k - m] if k - m >= 0 else 0.0
        return _split_step(t, y, v, old, new, f, h, max_step, cyl)

    for k in range(n):
        if changes and k in changes:
            cyl, ctl = changes[k]
        t = k * h
        if coupling == "plant-first":
            y, v = plant(t, y, v, held)
        u = smc.control(y, v, r(t), ym, vm, ctl)[0]
        ym, vm = smc.reference_step(ym, vm, r(t), smc.transition_matrix(ctl.am1, ctl.am2, h), ctl.am1, ctl.bm)
        if coupling != "plant-first":
            y, v = plant(t, y, v, held if coupling == "delay" else u)
        held = u
        rows.append(((k + 1) * h, y, u))
    return rows


def _split_step(t, y, v, old, new, f, h, max_step, cyl):
    """One step: `old` held on [t, t + f·h), `new` after; the substep holding t + f·h split there."""
    n = cylinder.substeps(h, max_step)
    dt = h / n
    position = f * n  # the switch in substep units
    i_switch = math.floor(position)
    on_boundary = abs(position - round(position)) < 1e-9 * n
    for i in range(n):
        start = t + i * dt
        if i == i_switch and not on_boundary:
            first = (position - i) * dt
            y, v = cylinder.rk4_step(start, y, v, old, first, cyl)
            y, v = cylinder.rk4_step(start + first, y, v, new, dt - first, cyl)
        else:
            y, v = cylinder.rk4_step(start, y, v, old if i + 0.5 < position else new, dt, cyl)
    return y, v
