"""pneucosim's master against fmpy.ssp.simulate_ssp on the exported SSP of the same scenario.

    python bench/ssp_ratio.py [--stop 15] [--h 1e-3] [--repeat 3]

Exports scenarios/quickstart.yaml (15 s at 1 ms) as an SSP (three FMUs: the reference is a
SignalSource FMU there) and times, in this process, the fastest of R interleaved repeats of
(a) fmpy.ssp's simulate_ssp on it with export.ssp.fmpy_options (every output recorded at every step),
(b) pneucosim.run on the scenario, trace in memory at every step (the like-for-like figure), and
(c) pneucosim.run with the scenario's own output interval (what `pneucosim run` records).
Prints the ratios b/a and c/a. fmpy's loads (extracting and instantiating each FMU) are in (a),
pneucosim's are in (b) and (c): both are whole calls.
"""
import argparse
import math
import tempfile
import time
from pathlib import Path

from fmpy.ssp.simulation import simulate_ssp

import pneucosim
from pneucosim.builtin import kinds
from pneucosim.export import ssp

ROOT = Path(__file__).resolve().parent.parent


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=15.0)
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    settings = {"master.stop_time": args.stop, "master.step": args.h}
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python")
        scenario = str(ROOT / "scenarios/quickstart.yaml")
        archive = pneucosim.export_ssp(scenario, Path(tmp) / "q.ssp", set=settings, fmu_dir=fmu_dir)
        options = ssp.fmpy_options(archive)
        every = {**settings, "output.interval": args.h}
        fmpy_t = ours_every = ours = math.inf
        for _ in range(max(1, args.repeat)):
            fmpy_t = min(fmpy_t, timed(lambda: simulate_ssp(str(archive), **options)))
            ours_every = min(ours_every, timed(lambda: pneucosim.run(scenario, set=every, fmu_dir=fmu_dir, plot=False)))
            ours = min(ours, timed(lambda: pneucosim.run(scenario, set=settings, fmu_dir=fmu_dir, plot=False)))
    n = round(args.stop / args.h)
    print(f"quickstart, {args.stop:g} s at h = {args.h:g} ({n} steps), fastest of {args.repeat}")
    print(f"fmpy.ssp.simulate_ssp (3 FMUs, all outputs every step)  {fmpy_t:7.2f} s")
    print(f"pneucosim.run, trace every step (in memory)              {ours_every:7.2f} s   ratio {ours_every / fmpy_t:5.2f}")
    print(f"pneucosim.run, the scenario's output interval            {ours:7.2f} s   ratio {ours / fmpy_t:5.2f}")


if __name__ == "__main__":
    main()
