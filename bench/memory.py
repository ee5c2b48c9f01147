"""Memory of a run does not grow with the number of steps.

    python bench/memory.py [--steps N]

Runs the quickstart loop for N and 10·N steps with a trace row at every step and prints the peak
of Python allocations during each run (tracemalloc) and their ratio, measured in the same process.
A ratio near 1 means the recorder and the metrics stream; a ratio near 10 would mean they keep rows.
"""
import argparse
import tempfile
import tracemalloc
from pathlib import Path

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.fmi import build as fmus

ROOT = Path(__file__).resolve().parent.parent


def peak(raw, n, h, out, fmu_dir):
    for item in (f"master.step={h}", f"master.stop_time={n * h}", f"metrics.transient={n * h / 2}",
                 f"output.interval={h}"):
        raw = scenario.apply_override(raw, item)
    s = scenario.parse(raw)
    tracemalloc.start()
    runner.run(s, out, plot=False, fmu_dir=fmu_dir)
    _, top = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return top


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    args = ap.parse_args()
    raw = scenario.read(ROOT / "scenarios/quickstart.yaml").raw
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        fmus.build_all(fmu_dir)
        peak(raw, 100, 1e-4, Path(tmp) / "warm", fmu_dir)  # imports and caches outside the measurement
        small = peak(raw, args.steps, 1e-4, Path(tmp) / "a", fmu_dir)
        large = peak(raw, 10 * args.steps, 1e-4, Path(tmp) / "b", fmu_dir)
        rows = sum(1 for _ in open(Path(tmp) / "b" / "trace.csv"))
    print(f"peak Python allocations: {args.steps} steps {small / 1e3:.0f} kB, "
          f"{10 * args.steps} steps {large / 1e3:.0f} kB ({rows} trace rows); ratio {large / small:.2f}")


if __name__ == "__main__":
    main()
