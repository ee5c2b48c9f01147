"""Sweep scaling: scenarios/sweep_quick.yaml with 1 and 2 workers, on the local pool and on Dask.

    python bench/sweep_scaling.py [--repeat 2] [--no-dask]

For each executor (local spawn pool; Dask LocalCluster, processes, one thread each) and worker count,
the fastest of R runs of pneucosim.sweep(sweep_quick, workers=W) without an out folder (no
heatmaps), with the speed-up wall(1) / wall(2). Then what limits it, measured in the same run:
    work         the sum of the points' own times in their workers (point_wall_time_s)
    ideal        max(work / W, the longest point): the wall time of perfect scheduling
    start-up     a fresh pool's first result of a trivial task (spawn, interpreter, imports)
    first point  the extra time of a worker's first run over its second of the same point (imports of
                 fmpy and the runner, extracting and loading both FMUs)
    heatmaps     drawing the two heatmaps of a finished sweep (serial, in the parent; the CLI draws
                 them, pneucosim.sweep without out does not)
    machine      the machine's own parallel throughput: a pure-Python loop in two spawned processes at once
                 against the same loop alone (2.00 on two free cores), three times
    bound        the best 2-worker speed-up this run allows: wall(1) / (fixed + work(2) / 2), with
                 fixed = wall(1) - work(1), the part of the 1-worker sweep that is not the points' own
                 work (start-up, imports, dispatch, shut-down), paid once whatever the worker count
The FMUs are built before the clock starts (in a temporary folder).
"""
import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import pneucosim
from pneucosim.builtin import kinds
from pneucosim.sweeps import executors, spec

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "scenarios/sweep_quick.yaml"


def startup():
    t0 = time.perf_counter()
    pool = executors.LocalPool(1)
    try:
        pool.submit(os.getpid).result()
        return time.perf_counter() - t0
    finally:
        pool.close()


def burn(n=10_000_000):
    """A pure-Python loop; its own wall time."""
    t0, x = time.perf_counter(), 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def machine():
    """Throughput of two pure-Python processes at once over one alone (the pool's workers, started first)."""
    pool = executors.LocalPool(2)
    try:
        [f.result() for f in [pool.submit(time.sleep, 0.5) for _ in range(2)]]  # both workers up
        one = pool.submit(burn).result()
        t0 = time.perf_counter()
        futures = [pool.submit(burn) for _ in range(2)]
        [f.result() for f in futures]
        return 2 * one / (time.perf_counter() - t0)
    finally:
        pool.close()


def first_point(fmu_dir):
    point = spec.check(spec.read(SWEEP), fmu_dir)[0]
    pool = executors.LocalPool(1)
    try:
        args = (executors.run_point, point.raw, str(SWEEP.parent), str(fmu_dir))
        first = pool.submit(*args).result()["point_wall_time_s"]
        second = pool.submit(*args).result()["point_wall_time_s"]
        return first - second
    finally:
        pool.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    schedulers = [None] + ([] if args.no_dask else ["local"])
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python", standalone=None)
        os.environ["PNEUCOSIM_FMU_DIR"] = str(fmu_dir)
        wall, work, longest = {}, {}, {}
        for _ in range(max(1, args.repeat)):
            for scheduler in schedulers:
                for w in (1, 2):
                    t0 = time.perf_counter()
                    result = pneucosim.sweep(SWEEP, workers=w, scheduler=scheduler, fmu_dir=fmu_dir)
                    key, seconds = (scheduler, w), time.perf_counter() - t0
                    if seconds < wall.get(key, math.inf):  # work and longest point of the fastest repeat
                        times = [r["point_wall_time_s"] for r in result.rows]
                        wall[key], work[key], longest[key] = seconds, sum(times), max(times)
        up, first = startup(), first_point(fmu_dir)
        throughput = [machine() for _ in range(3)]
        from pneucosim.sweeps.heatmaps import sweep_heatmaps
        t0 = time.perf_counter()
        sweep_heatmaps(spec.read(SWEEP), result.rows, Path(tmp), None)
        heat = time.perf_counter() - t0
    print(f"sweep_quick ({len(result.rows)} points), fastest of {args.repeat}")
    print("| executor | workers | wall [s] | work [s] | ideal [s] | wall - ideal [s] | speed-up |")
    print("|---|---|---|---|---|---|---|")
    for scheduler in schedulers:
        for w in (1, 2):
            key = (scheduler, w)
            ideal = max(work[key] / w, longest[key])
            name = "local pool" if scheduler is None else "Dask LocalCluster"
            print(f"| {name} | {w} | {wall[key]:.2f} | {work[key]:.2f} | {ideal:.2f} | {wall[key] - ideal:.2f} | "
                  f"{wall[(scheduler, 1)] / wall[key]:.2f} |")
    for scheduler in schedulers:
        one, two = (scheduler, 1), (scheduler, 2)
        fixed = wall[one] - work[one]
        name = "local pool" if scheduler is None else "Dask LocalCluster"
        print(f"{name}: fixed cost {fixed:.2f} s, work {work[one]:.2f} s (1 worker) / {work[two]:.2f} s (2), "
              f"speed-up bound {wall[one] / (fixed + work[two] / 2):.2f}, measured {wall[one] / wall[two]:.2f}")
    print("machine: two pure-Python processes at once / one alone: "
          + ", ".join(f"{x:.2f}" for x in throughput) + " (2.00 on two free cores)")
    print(f"pool start-up to a first trivial result: {up:.2f} s; a worker's first point costs {first:.2f} s "
          f"more than its second (imports, FMU extraction and loading); the heatmaps take {heat:.2f} s")


if __name__ == "__main__":
    main()
