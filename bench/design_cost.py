"""Cost of `pneucosim design` (the time-varying model, no co-simulation) against one co-simulation.

    python bench/design_cost.py [SCENARIO] [--steps 1e-4,1e-3]

For each step h and algorithm: the wall time of design_point (the model's δ_min by bisection, the
frozen limit and the predicted error) and of one co-simulation of the same scenario at that h (metrics
on, no trace), measured in the same run, and their ratio. The issue's target: ratio < 1.
"""
import argparse
import time
from pathlib import Path

from pneucosim.analysis.studies import design
from pneucosim.config import scenario
from pneucosim.cosim import runner

ROOT = Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(ROOT / "scenarios/boundary_paper.yaml"))
    ap.add_argument("--steps", default="1e-4,1e-3")
    args = ap.parse_args()
    s0 = scenario.read(args.scenario)
    print(f"{'h':>8s} {'algorithm':>13s} {'design [s]':>11s} {'one run [s]':>12s} {'ratio':>6s}")
    for h in (float(x) for x in args.steps.split(",")):
        for algorithm in ("gauss-seidel", "jacobi"):
            s = design.variant(s0, h, algorithm, {})
            runner.run(s, None, trace=False, plot=False)  # warm: FMUs built and loaded once
            started = time.perf_counter()
            design.design_point(s, h, algorithm, None, 1.2)
            t_design = time.perf_counter() - started
            started = time.perf_counter()
            runner.run(s, None, trace=False, plot=False)
            t_run = time.perf_counter() - started
            print(f"{h:8.3g} {algorithm:>13s} {t_design:11.3f} {t_run:12.3f} {t_design / t_run:6.2f}")


if __name__ == "__main__":
    main()
