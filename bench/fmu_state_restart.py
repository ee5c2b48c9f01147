"""What the native FMUs' FMU state gains a boundary search: each trial restarts from the state stored
at the start of the study window instead of running from t = 0.

    python bench/fmu_state_restart.py [--trials N] [--h H] [--window T0] [--stop T1] [--fmi 2|3]

A host's own loop over fmpy (Gauss-Seidel [controller, plant], r = sin(πt/2), the quickstart's
parameters): a trial sets the boundary layer δ at t0 = --window and is judged on max |e| over
[t0, t1]. "from t = 0" runs every trial from the start with δ switched at t0 (as an event would);
"restart" runs once to t0, stores both FMUs' states (fmi2GetFMUstate / fmi3GetFMUState) and starts
every trial from them. Prints the CPU time of each, their ratio, and checks that every trial's e over
the window is the same bit for bit both ways. (pneucosim's own boundary study needs no stored state:
scenarios/boundary_paper.yaml starts on the loop's periodic orbit at t0, computed in closed form; this
is what a model without such a formula gains.)
"""
import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from pneucosim.builtin import kinds


def open_fmu(path, name, fmi):
    md = read_model_description(str(path))
    cls, token = (FMU3Slave, md.instantiationToken) if fmi == 3 else (FMU2Slave, md.guid)
    fmu = cls(guid=token, unzipDirectory=extract(str(path)), modelIdentifier=name, instanceName=name)
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


class Loop:
    """The two FMUs and one Gauss-Seidel step."""

    def __init__(self, folder, fmi, h):
        self.fmi, self.h = fmi, h
        self.c, self.cv = open_fmu(folder / "SlidingModeController.fmu", "SlidingModeController", fmi)
        self.p, self.pv = open_fmu(folder / "PneumaticCylinder.fmu", "PneumaticCylinder", fmi)
        self.set = "setFloat64" if fmi == 3 else "setReal"
        self.get = "getFloat64" if fmi == 3 else "getReal"
        getattr(self.c, self.set)([self.cv["delta"]], [25.0])
        for fmu in (self.c, self.p):
            if fmi == 3:
                fmu.enterInitializationMode(startTime=0.0)
            else:
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
            fmu.exitInitializationMode()

    def run(self, k0, k1, delta=None, at=None, window=None):
        """Steps k0 .. k1 - 1; delta is set before step `at`; returns e of the steps from `window` on."""
        c, p, cv, pv, h = self.c, self.p, self.cv, self.pv, self.h
        s, g = getattr(c, self.set), getattr(p, self.get)
        errors = []
        y, v = g([pv["y"], pv["v"]])
        for k in range(k0, k1):
            t = k * h
            if k == at:
                s([cv["delta"]], [delta])
            s([cv["y"], cv["v"], cv["r"]], [y, v, math.sin(0.5 * math.pi * t)])
            c.doStep(t, h)
            u, e = getattr(c, self.get)([cv["u"], cv["e"]])
            getattr(p, self.set)([pv["u"]], [u])
            p.doStep(t, h)
            y, v = g([pv["y"], pv["v"]])
            if window is not None and k >= window:
                errors.append(e)
        return errors

    def states(self):
        return [f.getFMUState() if self.fmi == 3 else f.getFMUstate() for f in (self.c, self.p)]

    def restore(self, states):
        for f, s in zip((self.c, self.p), states):
            (f.setFMUState if self.fmi == 3 else f.setFMUstate)(s)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--h", type=float, default=1e-4)
    parser.add_argument("--window", type=float, default=2.0)
    parser.add_argument("--stop", type=float, default=2.6)
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2)
    args = parser.parse_args()
    deltas = [0.3 * 1.25 ** i for i in range(args.trials)]
    k0, k1 = round(args.window / args.h), round(args.stop / args.h)
    with tempfile.TemporaryDirectory() as tmp:
        kinds.build_all(Path(tmp), kind="native", fmi=args.fmi)
        fresh = time.process_time()
        scratch = []
        for d in deltas:
            loop = Loop(Path(tmp), args.fmi, args.h)
            scratch.append(loop.run(0, k1, delta=d, at=k0, window=k0))
        fresh = time.process_time() - fresh
        restart = time.process_time()
        loop = Loop(Path(tmp), args.fmi, args.h)
        loop.run(0, k0)
        stored = loop.states()
        restored = []
        for d in deltas:
            loop.restore(stored)
            restored.append(loop.run(k0, k1, delta=d, at=k0, window=k0))
        restart = time.process_time() - restart
    same = all(a == b for a, b in zip(scratch, restored))
    print(f"{args.trials} trials, h = {args.h:g}, window [{args.window:g}, {args.stop:g}] s, FMI {args.fmi}.0")
    print("| from t = 0 [s CPU] | restart from the stored state [s CPU] | restart / from t = 0 | "
          "max|e| of each trial the same bit for bit |")
    print(f"| {fresh:.3f} | {restart:.3f} | {restart / fresh:.3f} | {same} |")
    print("max|e| per trial:", " ".join(f"{max(map(abs, e)):.4g}" for e in restored))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
