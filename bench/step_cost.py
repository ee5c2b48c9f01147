"""Cost of one communication step: pneucosim's FMI co-simulation against the plain in-process loop.

    python bench/step_cost.py [--steps N] [--h H] [--repeat R] [--wall]

Prints µs per step for (a) the closed loop written directly with the fmu_src functions (no FMI),
(b) pneucosim's master through the two FMUs with metrics on and no trace, (c) the same with a trace
every step, and the ratios b/a and c/a measured in the same run. The three are measured R times,
interleaved, and the fastest of each is kept.

The clock is this process's CPU time (time.process_time: the FMUs' Python runs in this process and
thread), so other processes' load on a shared machine does not enter the figures; --wall uses the
wall clock instead. For (b) and (c) it spans the stepping loop, from the observers' post_init (the
instances are initialised) to post_terminate, the observers and the recorder included.
"""
import argparse
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from pneucosim.builtin import kinds  # noqa: E402
from pneucosim.config import scenario  # noqa: E402
from pneucosim.cosim.events import EventApplier, SignalDriver  # noqa: E402
from pneucosim.cosim.master import Execution  # noqa: E402
from pneucosim.cosim.metrics import MetricsObserver  # noqa: E402
from pneucosim.cosim.observer import Observer  # noqa: E402
from pneucosim.cosim.recorder import Recorder, decimation  # noqa: E402
from pneucosim.cosim.system import plan as make_plan  # noqa: E402
from pneucosim.fmu_src import smc  # noqa: E402

from support.loops import closed_loop  # noqa: E402

CLOCK = time.process_time


class Clock(Observer):
    """Reads the clock when the loop starts and when it ends."""

    def post_init(self, ex, t):
        self.start = CLOCK()

    def post_terminate(self, ex, error):
        self.seconds = CLOCK() - self.start


def quickstart(h, n):
    """The quickstart scenario at step h for n steps, metrics over the second half, a row every step."""
    raw = scenario.read(Path(__file__).resolve().parent.parent / "scenarios/quickstart.yaml").raw
    for item in (f"master.step={h}", f"master.stop_time={n * h}", f"metrics.transient={n * h / 2}",
                 f"output.interval={h}"):
        raw = scenario.apply_override(raw, item)
    return scenario.parse(raw)


def cosim(s, trace_path, fmu_dir, loop=None):
    """runner.run's observers (signals, events, metrics, and the recorder when tracing) plus the clock;
    loop: the master's loop (None: PNEUCOSIM_KERNEL, by default the compiled one)."""
    clock = Clock()
    observers = [SignalDriver(), EventApplier(), MetricsObserver()]
    if trace_path is not None:
        observers.append(Recorder(trace_path, decimation(s.output.interval, s.master.step)))
    Execution(make_plan(s, fmu_dir), observers + [clock], loop=loop).run()
    return clock.seconds


def main():
    global CLOCK
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--h", type=float, default=1e-4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--wall", action="store_true", help="wall clock instead of CPU time")
    args = ap.parse_args()
    CLOCK = time.perf_counter if args.wall else time.process_time
    h, n = args.h, args.steps
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python")
        s = quickstart(h, n)
        ctl = smc.PAPER_CONTROLLER._replace(delta=25.0)
        plain = untraced = traced = math.inf
        for _ in range(max(1, args.repeat)):
            t0 = CLOCK()
            closed_loop(h, n, "none", ctl=ctl, r=lambda t: math.sin(0.5 * math.pi * t))
            plain = min(plain, (CLOCK() - t0) / n)
            untraced = min(untraced, cosim(s, None, fmu_dir) / n)
            (Path(tmp) / "run").mkdir()
            traced = min(traced, cosim(s, Path(tmp) / "run" / "trace.csv", fmu_dir) / n)
            shutil.rmtree(Path(tmp) / "run")
    print(f"h = {h:g}, {n} steps")
    print(f"plain in-process loop      {plain * 1e6:8.2f} µs/step")
    print(f"co-simulation, no trace    {untraced * 1e6:8.2f} µs/step   ratio {untraced / plain:5.2f}")
    print(f"co-simulation, trace/step  {traced * 1e6:8.2f} µs/step   ratio {traced / plain:5.2f}")


if __name__ == "__main__":
    main()
