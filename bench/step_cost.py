"""Cost of one communication step: pneucosim's FMI co-simulation against the plain in-process loop.

    python bench/step_cost.py [--steps N] [--h H] [--repeat R]

Prints µs per step for (a) the closed loop written directly with the fmu_src functions (no FMI),
(b) pneucosim's master through the two FMUs with metrics on and no trace, (c) the same with a trace
every step, and the ratios b/a and c/a measured in the same run. The three are measured R times,
interleaved, and the fastest of each is kept: on a shared machine the minimum is the cost, the rest
is other processes' load.
"""
import argparse
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from pneucosim.config import scenario  # noqa: E402
from pneucosim.cosim import runner  # noqa: E402
from pneucosim.fmi import build as fmus  # noqa: E402
from pneucosim.fmu_src import smc  # noqa: E402

from loops import closed_loop  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--h", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    h, n = args.h, args.steps
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        fmus.build_all(fmu_dir)
        raw = scenario.read(Path(__file__).resolve().parent.parent / "scenarios/quickstart.yaml").raw
        for item in (f"master.step={h}", f"master.stop_time={n * h}", f"metrics.transient={n * h / 2}",
                     f"output.interval={h}"):
            raw = scenario.apply_override(raw, item)
        s = scenario.parse(raw)
        ctl = smc.PAPER_CONTROLLER._replace(delta=25.0)
        plain = cosim = traced = math.inf
        for _ in range(max(1, args.repeat)):
            t0 = time.perf_counter()
            closed_loop(h, n, "none", ctl=ctl, r=lambda t: math.sin(0.5 * math.pi * t))
            plain = min(plain, (time.perf_counter() - t0) / n)
            cosim = min(cosim, runner.run(s, None, trace=False, fmu_dir=fmu_dir).metrics["wall_time_s"] / n)
            run = runner.run(s, Path(tmp) / "run", plot=False, fmu_dir=fmu_dir)
            traced = min(traced, run.metrics["wall_time_s"] / n)
            shutil.rmtree(Path(tmp) / "run")
    print(f"h = {h:g}, {n} steps")
    print(f"plain in-process loop      {plain * 1e6:8.2f} µs/step")
    print(f"co-simulation, no trace    {cosim * 1e6:8.2f} µs/step   ratio {cosim / plain:5.2f}")
    print(f"co-simulation, trace/step  {traced * 1e6:8.2f} µs/step   ratio {traced / plain:5.2f}")


if __name__ == "__main__":
    main()
