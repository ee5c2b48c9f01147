"""Where the time of one co-simulation step goes, and the floor no Python-side change can remove.

    python bench/step_floor.py [--steps N] [--h H] [--repeat R]

Measured in one process in CPU time (time.process_time, as step_cost.py), the fastest of R
interleaved repeats each, on the quickstart scenario (Gauss-Seidel [controller, plant], metrics
on, no trace):

    co-simulation            pneucosim's stepping loop (step_cost.py's "no trace"), with the compiled
                             loop (cosim/kernel.c) and with the Python loop (PNEUCOSIM_KERNEL=python)
    FMU classes in-process   the same six calls made from Python straight on the two Fmi2Slave
                             objects (set_real, do_step, get_real), no FMI: our FMU-side Python
    physics only             smc.control + reference_step + cylinder.advance, nothing else
    bridge floor             the six fmi2 calls of one step with the FMU classes' set_real/do_step/
                             get_real replaced by no-ops: from the compiled loop, pythonfmu's C++ bridge
                             alone (argument lists, PyObject_CallMethod, status); from the Python loop,
                             ctypes on top

and derives, per loop: master side = co-simulation - FMU classes - bridge floor (for the compiled
loop: the observers' block hooks, the signal, the loop in C). The compiled loop's bridge floor plus
the physics is the least a step through two pythonfmu FMUs can cost.
"""
import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "fmu_src"))
sys.path.insert(0, str(ROOT / "bench"))

from pneucosim.builtin import kinds  # noqa: E402
from pneucosim.cosim import kernel  # noqa: E402
from pneucosim.cosim.blocks import BLOCK_STEPS  # noqa: E402
from pneucosim.cosim.master import Execution  # noqa: E402
from pneucosim.cosim.system import plan as make_plan  # noqa: E402
from pneucosim.fmu_src import cylinder, smc  # noqa: E402

from step_cost import cosim as cosim_loop  # noqa: E402
from step_cost import quickstart  # noqa: E402

clock = time.process_time


def physics(h, n):
    ctl, cyl = smc.PAPER_CONTROLLER._replace(delta=25.0), cylinder.PAPER_CYLINDER
    phi = smc.transition_matrix(ctl.am1, ctl.am2, h)
    y = v = ym = vm = 0.0
    t0 = clock()
    for k in range(n):
        t = k * h
        r = math.sin(0.5 * math.pi * t)
        u = smc.control(y, v, r, ym, vm, ctl)[0]
        ym, vm = smc.reference_step(ym, vm, r, phi, ctl.am1, ctl.bm)
        y, v = cylinder.advance(t, y, v, u, h, 1e-4, cyl)
    return (clock() - t0) / n


def classes(h, n):
    from pneumatic_cylinder import PneumaticCylinder
    from sliding_mode_controller import SlidingModeController
    c, p = SlidingModeController(instance_name="c"), PneumaticCylinder(instance_name="p")
    c.delta = 25.0
    c.exit_initialization_mode()
    p.exit_initialization_mode()
    vr = {name: {var.name: ref for ref, var in s.vars.items()} for name, s in (("c", c), ("p", p))}
    c_in, c_out = [vr["c"][x] for x in ("y", "v", "r")], [vr["c"][x] for x in ("u", "e", "S", "delta")]
    p_in, p_out = [vr["p"]["u"]], [vr["p"][x] for x in ("y", "v")]
    y = v = 0.0
    t0 = clock()
    for k in range(n):
        t = k * h
        c.set_real(c_in, [y, v, math.sin(0.5 * math.pi * t)])
        c.do_step(t, h)
        u = c.get_real(c_out)[0]
        p.set_real(p_in, [u])
        p.do_step(t, h)
        y, v = p.get_real(p_out)
    return (clock() - t0) / n


def bridge_floor(s, h, n, compiled):
    """The master's calls for n steps with the FMU-side methods emptied (run last: they stay empty)."""
    ex = Execution(make_plan(s, None))
    with ex.system.started() as system:
        inst = system.instances
        ex._out = {k: inst[k].real_port(ex.outputs[k]) for k in inst}
        ex._in = {k: inst[k].real_port(ex.inputs[k]) for k in inst}
        units = ex._units(inst)
        for module, cls in (("pneumatic_cylinder", "PneumaticCylinder"),
                            ("sliding_mode_controller", "SlidingModeController")):
            klass = getattr(sys.modules[module], cls)
            klass.do_step = lambda self, t, dt: True
            klass.set_real = lambda self, vrs, values: None
            klass.get_real = lambda self, vrs: [0.0] * len(vrs)
        if compiled:
            loop = kernel.CompiledLoop(units, False, [], [], [], BLOCK_STEPS)
            t0 = clock()
            for k in range(0, n, BLOCK_STEPS):
                loop.run(0.0, h, h, k, min(BLOCK_STEPS, n - k))
            return (clock() - t0) / n
        step = ex._step_function(units)
        t0 = clock()
        for k in range(n):
            step(k * h, h)
        return (clock() - t0) / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--h", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    h, n = args.h, args.steps
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python")
        s = quickstart(h, n)
        best = {"compiled": math.inf, "python": math.inf}
        fmu = phys = math.inf
        for _ in range(max(1, args.repeat)):
            for loop in best:
                best[loop] = min(best[loop], cosim_loop(s, None, fmu_dir, "c" if loop == "compiled" else "python") / n)
            fmu = min(fmu, classes(h, n))
            phys = min(phys, physics(h, n))
        import os
        os.environ["PNEUCOSIM_FMU_DIR"] = str(fmu_dir)
        floor = {loop: min(bridge_floor(s, h, n, loop == "compiled") for _ in range(max(1, args.repeat)))
                 for loop in best}
    print(f"h = {h:g}, {n} steps, µs per step (fastest of {args.repeat})")
    print(f"FMU classes in-process               {fmu * 1e6:7.2f}   (our set_real/do_step/get_real)")
    print(f"  of which physics only              {phys * 1e6:7.2f}")
    for loop, what in (("compiled", "pythonfmu"), ("python", "ctypes + pythonfmu")):
        print(f"co-simulation, {loop + ' loop':14s}        {best[loop] * 1e6:7.2f}")
        print(f"  bridge floor: {what:19s}  {floor[loop] * 1e6:7.2f}   (6 fmi2 calls, FMU side no-op)")
        print(f"  FMU classes in-process             {fmu * 1e6:7.2f}")
        print(f"  master side (the rest)             {(best[loop] - fmu - floor[loop]) * 1e6:7.2f}   "
              f"(loop, signal, events, metrics)")
    print(f"floor (compiled bridge + physics)    {(floor['compiled'] + phys) * 1e6:7.2f}")

if __name__ == "__main__":
    main()
