"""Wall time of a 6 s run of the PneumaticRig on native FMUs against the pythonfmu FMUs.

    python bench/rig_speed.py [--repeat R] [--fmi 2|3] [--no-python]

The run (issue 23's speed target: native <= 0.3 s): the rig's 50 mm step experiment, r = 50 mm for
3 s then 0 (a pulse), the controller's sat law with delta = 6000 (p = 500, c1 = 2, am1 = 64, am2 = 16,
bm = 64), h = 1e-3, Gauss-Seidel [controller, plant], M0 = 30 kg then 100 kg by an event at t = 3 s,
the rig's default max_step = 2e-5 (50 RK4 substeps a step), a trace of 6 outputs every 1 ms and the
metrics. Each kind's FMUs are built first (not timed) into a temporary folder. The clock is the wall
clock around pneucosim.run (time.perf_counter), what a user waits for:

    native     the first run in this process (it imports the package and loads the FMUs and the compiled
               loop once), then the fastest of R more
    CLI        `pneucosim run` of the same scenario as a YAML file (a new process: the interpreter, the
               imports, the checks, the run and its results folder without the figure), the fastest of 3
    pythonfmu  one run (about 0.05 ms per RK4 substep: some 15 s)

and the ratio pythonfmu / native (fastest). A sanity line says whether both traces are equal bit for
bit. Another process on the machine's two cores shows in these figures: run it on a quiet machine.
"""
import argparse
import copy
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

import pneucosim
from pneucosim.builtin import build as fmus
from pneucosim.builtin import native

SCENARIO = {
    "name": "rig_speed",
    "master": {"algorithm": "gauss-seidel", "order": ["controller", "plant"], "step": 1e-3, "start_time": 0.0,
               "stop_time": 6.0},
    "fmus": {"controller": {"fmu": "SlidingModeController",
                            "parameters": {"law": "sat", "delta": 6000.0, "p": 500.0, "c1": 2.0, "am1": 64.0,
                                           "am2": 16.0, "bm": 64.0}},
             "plant": {"fmu": "PneumaticRig", "parameters": {"M0": 30.0}}},
    "connections": [["plant.y", "controller.y"], ["plant.v", "controller.v"], ["controller.u", "plant.u"]],
    "signals": {"controller.r": {"type": "pulse", "low": 0.0, "high": 50.0, "width": 3.0, "period": 6.0}},
    "events": [{"time": 3.0, "set": {"plant.M0": 100.0}}],
    "output": {"interval": 1e-3, "variables": ["plant.y", "plant.v", "plant.p1", "plant.p2", "controller.u",
                                               "controller.e"]},
    "metrics": {"transient": 0.5},
}
MODELS = ("SlidingModeController", "PneumaticRig")


def timed(folder: Path):
    """(wall seconds, result) of one run on the FMUs in folder."""
    start = time.perf_counter()
    result = pneucosim.run(copy.deepcopy(SCENARIO), plot=False, fmu_dir=folder)
    return time.perf_counter() - start, result


def cli_wall(folder: Path, work: Path) -> float:
    """The fastest of 3 wall times of `pneucosim run` on the scenario as a file, FMUs from folder."""
    path = work / "rig_speed.yaml"
    path.write_text(yaml.safe_dump(SCENARIO, sort_keys=False))
    command = [sys.executable, "-m", "pneucosim.cli", "run", str(path), "--out", str(work / "out"), "--overwrite",
               "--no-plot", "--quiet", "--fmu-dir", str(folder)]
    walls = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run(command, check=True)
        walls.append(time.perf_counter() - start)
    shutil.rmtree(work / "out")
    return min(walls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="native runs after the first (default 5)")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of the native FMUs")
    parser.add_argument("--no-python", action="store_true", help="skip the pythonfmu run (some 15 s)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="rig-speed-") as tmp:
        native_dir, python_dir = Path(tmp) / "native", Path(tmp) / "python"
        for name in MODELS:
            native.build(name, native_dir, args.fmi)
            if not args.no_python:
                fmus.build(name, python_dir, warn_win64=False)
        first, result = timed(native_dir)
        kinds = {f["kind"] for f in result.manifest["fmus"].values()}
        best = min(timed(native_dir)[0] for _ in range(args.repeat))
        print(f"native FMI {args.fmi} ({', '.join(sorted(kinds))}, loop {result.manifest['loop']}): "
              f"first run {first:.3f} s, fastest of {args.repeat} more {best:.3f} s wall "
              f"(target <= 0.3 s: {'met' if best <= 0.3 else 'NOT met'})")
        print(f"CLI (pneucosim run, a new process): {cli_wall(native_dir, Path(tmp)):.3f} s wall")
        print(f"  max |e| after 0.5 s: {np.abs(result.trace['controller.e'][500:]).max():.3f} mm, "
              f"y(3 s) = {result.trace['plant.y'][3000]:.3f} mm")
        if args.no_python:
            return
        slow, python = timed(python_dir)
        print(f"pythonfmu: {slow:.2f} s wall ({len(result.trace) - 1} steps, "
              f"{slow / ((len(result.trace) - 1) * 50) * 1e3:.3f} ms per RK4 substep)")
        print(f"ratio pythonfmu / native (fastest): {slow / best:.0f}x")
        same = all(np.array_equal(result.trace[n].view(np.uint64), python.trace[n].view(np.uint64))
                   for n in result.trace.dtype.names)
        print(f"sanity: the two kinds' traces are {'equal bit for bit' if same else 'DIFFERENT'}")


if __name__ == "__main__":
    main()
