"""Cost of one boundary search (one (h, algorithm) pair) against one run of the same scenario.

    python bench/boundary_cost.py [--h 1e-5] [--workers 1,2] [--repeat 2]
    python bench/boundary_cost.py --study [--steps 1e-7:1e-3:9] [--workers 2] [--kind native]

On scenarios/boundary_paper.yaml at step h, for each algorithm, the fastest of R repeats of
    one run        a co-simulation at the model's δ_min (runner.run, no trace), as a trial runs
    one pair       analysis.studies.study.run_study for that single pair with W workers: the theory task,
                   then the search around its prediction (W = 1 runs in this process; W > 1 starts a
                   local pool, whose start-up is included)
and prints runs per pair, the wall time per pair and the ratio pair / run (target <= 4.5 with 1
worker). The old bisection needed 8 runs plus the theory after it.

--study instead times the whole study as a user runs it: `pneucosim boundary scenarios/boundary_paper.yaml
--steps S --algorithm both --set master.fmu_kind=K --workers W` in a new process, and prints its wall
time, the CPU time of it and its workers (user + system) and the peak resident set of the largest of
them (getrusage of the children, what /usr/bin/time -v reports), with the load average before and after.
"""
import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pneucosim.builtin import kinds
from pneucosim import api
from pneucosim.analysis.studies import boundary, study
from pneucosim.analysis.theory import theory

ROOT = Path(__file__).resolve().parent.parent


def whole_study(steps: str, workers: str, kind: str):
    """The CLI's boundary study in a child process: (wall s, CPU s of the child and its workers, peak RSS MB)."""
    with tempfile.TemporaryDirectory() as tmp:
        load = os.getloadavg()
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pneucosim", "boundary", str(ROOT / "scenarios/boundary_paper.yaml"),
                        "--steps", steps, "--algorithm", "both", "--set", f"master.fmu_kind={kind}", "--workers",
                        workers, "--out", str(Path(tmp) / "study"), "--quiet"], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    print(f"pneucosim boundary boundary_paper.yaml --steps {steps} --algorithm both, {kind} FMUs, {workers} workers")
    print("| wall [s] | CPU, user + system [s] | peak RSS [MB] | load average before, after |")
    print("|---|---|---|---|")
    print(f"| {wall:.1f} | {cpu:.1f} | {after.ru_maxrss / 1024:.0f} | {load[0]:.1f}, {os.getloadavg()[0]:.1f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=1e-5)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--study", action="store_true", help="time the whole four-decade study instead (see above)")
    ap.add_argument("--steps", default="1e-7:1e-3:9", help="--study: the study's steps")
    ap.add_argument("--kind", default="native", help="--study: master.fmu_kind")
    args = ap.parse_args()
    if args.study:
        return whole_study(args.steps, "2" if args.workers == "1,2" else args.workers, args.kind)
    workers = [int(w) for w in args.workers.split(",")]
    s = api.load(ROOT / "scenarios/boundary_paper.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python", standalone=None)
        os.environ["PNEUCOSIM_FMU_DIR"] = str(fmu_dir)
        print(f"boundary_paper, h = {args.h:g}, fastest of {args.repeat}")
        print("| algorithm | workers | runs | one run [s] | theory [s] | pair wall [s] | pair / run |")
        print("|---|---|---|---|---|---|---|")
        for algorithm in ("gauss-seidel", "jacobi"):
            trial = boundary.with_step(s, args.h, algorithm)
            t0 = time.perf_counter()
            guess = theory.theory_for(trial, model=True)["delta_min_model"]
            theory_s = time.perf_counter() - t0
            run, pair, runs = math.inf, {w: math.inf for w in workers}, {}
            for _ in range(max(1, args.repeat)):
                t0 = time.perf_counter()
                boundary.trial_metrics(trial, guess, fmu_dir)
                run = min(run, time.perf_counter() - t0)
                for w in workers:
                    t0 = time.perf_counter()
                    (row,) = study.run_study(s, [args.h], (algorithm,), workers=w, fmu_dir=fmu_dir)
                    pair[w] = min(pair[w], time.perf_counter() - t0)
                    runs[w] = row["runs"]
            for w in workers:
                print(f"| {algorithm} | {w} | {runs[w]} | {run:.2f} | {theory_s:.2f} | {pair[w]:.2f} | "
                      f"{pair[w] / run:.2f} |")


if __name__ == "__main__":
    main()
