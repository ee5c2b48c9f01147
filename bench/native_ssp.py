"""pneucosim.run on the native FMUs against fmpy.ssp and libcosim running the SSP exported with them.

    python bench/native_ssp.py [--stop 100] [--h 1e-3] [--repeat 3] [--breakdown]

Builds the native FMUs, exports scenarios/quickstart.yaml (100 s at 1 ms) as an SSP carrying them
(three FMUs: the reference is a SignalSource FMU there), with master.algorithm = jacobi: both hosts
are Jacobi masters, so pneucosim's Jacobi run is the one whose y they must reproduce (the cost of a
step is the same in both couplings). Times the fastest of R interleaved repeats of whole calls in
this process, each in wall-clock and in CPU time (time.process_time, every thread of the process:
libcosim steps its FMUs on a worker thread):

    fmpy.ssp      fmpy.ssp.simulate_ssp with export.ssp.fmpy_options (every output recorded every step)
    libcosim      libcosimpy: CosimExecution.from_ssp_file(archive, step), a last-value observer (the
                  least that gives y back: it reads every variable after every step), simulate_until(stop),
                  the execution destroyed; and the same without an observer
    pneucosim     pneucosim.run, the scenario's output interval (what `pneucosim run` records), and
                  with a trace row every step (in memory), plot=False

and prints pneucosim / host for each host (targets: fmpy.ssp <= 0.05, libcosim <= 1.0) and each
host's final y against pneucosim's Jacobi run. Every call includes its loads (extracting and
instantiating the FMUs) and its clean-up. libcosim's fixed-step algorithm (0.11): each step it
calls every FMU's doStep(t_k, h) (inputs set first, outputs read after), then copies every
connection's output to its input; after initialisation it has already made that exchange once:
pneucosim's Jacobi coupling. Without libcosimpy the libcosim rows say why they are missing.

--breakdown adds where pneucosim.run's CPU time goes, from four interleaved whole calls: the same
run stopped after one step with trace=False (the fixed cost: loading, instantiating, the results and
the manifest), the whole run with trace=False (plus the stepping), the run as above (plus the
recorder) and with a trace row every step; and the CPU time spent inside the recorder's hooks in the
last, per row (the recorder's own cost, without the difference of two noisy calls).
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
CLOCKS = ("wall", "cpu")


def clocked(fn):
    """(wall seconds, CPU seconds, fn's value) of one call."""
    w, c = time.perf_counter(), time.process_time()
    value = fn()
    return time.perf_counter() - w, time.process_time() - c, value


def libcosim_runner(archive: Path, h: float, stop: float):
    """A function running the SSP in libcosim (observe: with a last-value observer, returning the
    final y), or the reason libcosimpy cannot run it."""
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy._internal import get_last_error_message
    except ImportError as exc:
        return f"libcosimpy is not installed ({exc}): pip install libcosimpy"
    log_output_level(CosimLogLevel.WARNING)

    def run(observe: bool):
        try:
            execution = CosimExecution.from_ssp_file(str(archive), step_size=round(h * 1e9))
        except AssertionError:
            raise RuntimeError(f"libcosim cannot load {archive.name}: {get_last_error_message()}") from None
        observer = CosimObserver.create_last_value() if observe else None
        if observer is not None:
            execution.add_observer(observer)
        if not execution.simulate_until(round(stop * 1e9)):
            raise RuntimeError(f"libcosim: simulate_until failed: {get_last_error_message()}")
        if observer is None:
            return None  # the execution (and observer) are destroyed on return: inside the timed call
        plant = execution.slave_index_from_instance_name("plant")
        y = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}["y"]
        return observer.last_real_values(plant, [y])[0]
    try:
        run(False)
    except RuntimeError as exc:
        return str(exc)
    return run


def measure(scenario_path, settings, archive, fmu_dir, repeat, libcosim):
    """Fastest (wall, cpu) of each host over interleaved repeats, and the final ys."""
    options = ssp.fmpy_options(archive)
    every = {**settings, "output.interval": settings["master.step"]}
    calls = {
        "fmpy.ssp": lambda: float(simulate_ssp(str(archive), **options)["plant.y"][-1]),
        "pneucosim": lambda: float(pneucosim.run(scenario_path, set=settings, fmu_dir=fmu_dir, plot=False).trace["plant.y"][-1]),
        "pneucosim, trace every step": lambda: float(pneucosim.run(scenario_path, set=every, fmu_dir=fmu_dir,
                                                                   plot=False).trace["plant.y"][-1]),
    }
    if callable(libcosim):
        calls["libcosim"] = lambda: libcosim(True)
        calls["libcosim, no observer"] = lambda: libcosim(False)
    best = {name: {c: math.inf for c in CLOCKS} for name in calls}
    final = {}
    for _ in range(max(1, repeat)):
        for name, fn in calls.items():
            wall, cpu, final[name] = clocked(fn)
            best[name] = {"wall": min(best[name]["wall"], wall), "cpu": min(best[name]["cpu"], cpu)}
    return best, final


def report(best, final, libcosim, args, n):
    print(f"quickstart (jacobi), {args.stop:g} s at h = {args.h:g} ({n} steps), native FMUs, fastest of {args.repeat}")
    print("| call | wall [s] | CPU [s] |")
    print("|---|---|---|")
    for name, t in best.items():
        print(f"| {name} | {t['wall']:.3f} | {t['cpu']:.3f} |")
    print()
    print("| pneucosim.run / host | target | wall | CPU | trace every step: wall | CPU |")
    print("|---|---|---|---|---|---|")
    ours, every = best["pneucosim"], best["pneucosim, trace every step"]
    for host, target in (("fmpy.ssp", "≤ 0.05"), ("libcosim", "≤ 1.0"), ("libcosim, no observer", "–")):
        if host not in best:
            continue
        t = best[host]
        print(f"| {host} | {target} | **{ours['wall'] / t['wall']:.3f}** | **{ours['cpu'] / t['cpu']:.3f}** | "
              f"{every['wall'] / t['wall']:.3f} | {every['cpu'] / t['cpu']:.3f} |")
    if not callable(libcosim):
        print(f"libcosim: not run: {libcosim}")
    y = final["pneucosim"]
    for host in ("fmpy.ssp", "libcosim"):
        if host in final:
            print(f"final y: {host} {final[host]!r}, pneucosim (jacobi) {y!r}, difference {abs(final[host] - y):.1e}")


class RecorderClock:
    """Adds up the CPU time spent in the recorder's hooks (Recorder.post_block and post_step) while active."""

    def __init__(self):
        from pneucosim.cosim.recorder import Recorder
        self.cls, self.seconds, self.saved = Recorder, 0.0, {}

    def __enter__(self):
        for name in ("post_block", "post_step", "post_terminate"):
            hook = self.saved[name] = getattr(self.cls, name)

            def timed(*args, _hook=hook):
                c = time.process_time()
                try:
                    return _hook(*args)
                finally:
                    self.seconds += time.process_time() - c
            setattr(self.cls, name, timed)
        return self

    def __exit__(self, *exc):
        for name, hook in self.saved.items():
            setattr(self.cls, name, hook)


def breakdown(scenario_path, settings, fmu_dir, repeat):
    """Fastest CPU seconds of pneucosim.run stopped after one step, without a trace, with the scenario's
    trace and with a trace row every step; the recorder's own hooks timed inside the last."""
    s = pneucosim.load(scenario_path, settings)
    every = pneucosim.load(scenario_path, {**settings, "output.interval": settings["master.step"]})
    one = pneucosim.load(scenario_path, {**settings, "master.stop_time": settings["master.step"], "metrics.transient": 0.0})
    parts = {"one step": lambda: pneucosim.run(one, fmu_dir=fmu_dir, plot=False, trace=False),
             "no trace": lambda: pneucosim.run(s, fmu_dir=fmu_dir, plot=False, trace=False),
             "run": lambda: pneucosim.run(s, fmu_dir=fmu_dir, plot=False),
             "every": lambda: pneucosim.run(every, fmu_dir=fmu_dir, plot=False)}
    best = {name: math.inf for name in parts}
    hooks = math.inf
    for _ in range(max(1, repeat)):
        for name, fn in parts.items():
            best[name] = min(best[name], clocked(fn)[1])
        with RecorderClock() as clock:
            fn()
        hooks = min(hooks, clock.seconds)
    n = round(s.master.stop_time / s.master.step)
    rows = len(pneucosim.run(s, fmu_dir=fmu_dir, plot=False).trace)
    rows_every = len(pneucosim.run(every, fmu_dir=fmu_dir, plot=False).trace)
    loop, recorder = best["no trace"] - best["one step"], best["run"] - best["no trace"]
    print(f"\nwhere pneucosim.run's CPU time goes (fastest of {repeat} each):")
    print("| part | CPU [ms] | per step or row [µs] | measured as |")
    print("|---|---|---|---|")
    print(f"| fixed cost: load, instantiate, results, manifest | {best['one step'] * 1e3:.1f} | – | a run of one step, trace=False |")
    print(f"| stepping: kernel, native FMUs, signal, metrics | {loop * 1e3:.1f} | {loop / (n - 1) * 1e6:.2f} | "
          f"trace=False - one step |")
    print(f"| recorder, {rows} rows in memory | {recorder * 1e3:.1f} | {recorder / rows * 1e6:.2f} | run - trace=False |")
    every_cost = best["every"] - best["no trace"]
    print(f"| recorder, a row every step ({rows_every} rows) | {every_cost * 1e3:.1f} | {every_cost / rows_every * 1e6:.2f} | "
          f"trace every step - trace=False |")
    print(f"| of which the recorder's hooks | {hooks * 1e3:.1f} | **{hooks / rows_every * 1e6:.3f}** | "
          f"CPU time inside Recorder.post_block |")
    print(f"| pneucosim.run | {best['run'] * 1e3:.1f} | – | |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stop", type=float, default=100.0)
    ap.add_argument("--h", type=float, default=1e-3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--breakdown", action="store_true", help="also print where pneucosim.run's time goes")
    args = ap.parse_args()
    settings = {"master.stop_time": args.stop, "master.step": args.h, "master.algorithm": "jacobi"}
    scenario_path = str(ROOT / "scenarios/quickstart.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "native"
        kinds.build_all(fmu_dir, kind="native")
        archive = pneucosim.export_ssp(scenario_path, Path(tmp) / "q.ssp", set=settings, fmu_dir=fmu_dir)
        libcosim = libcosim_runner(archive, args.h, args.stop)
        best, final = measure(scenario_path, settings, archive, fmu_dir, args.repeat, libcosim)
        manifest = pneucosim.run(scenario_path, set=settings, fmu_dir=fmu_dir, plot=False).manifest
        assert {f["kind"] for f in manifest["fmus"].values()} == {"native"}, manifest["fmus"]
        report(best, final, libcosim, args, round(args.stop / args.h))
        if args.breakdown:
            breakdown(scenario_path, settings, fmu_dir, args.repeat)


if __name__ == "__main__":
    main()
