"""Memory of a run does not grow with the number of steps: peak RSS at N and at 10·N steps.

    python bench/memory.py [--steps N] [--factor F] [--every E]

POSIX only (Linux): each size runs in a fresh Python process (this script with --child), which
reports its own peak resident set size twice, from /proc/self/status (VmHWM) and from
getrusage(RUSAGE_SELF).ru_maxrss, so the interpreter, numpy, fmpy, the two FMUs' embedded Python
and every native allocation are counted, not only Python objects. The run is the quickstart loop
at h = 1e-4 with metrics at every step and a trace row every E steps written to trace.csv.
Prints both sizes and the ratio peak(F·N) / peak(N) (target <= 1.1 for N = 10^6, F = 10): a ratio
near 1 means the recorder and the metrics stream; near F would mean they keep rows.
"""
import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
H = 1e-4


def child(n, every, folder, fmu_dir):
    from pneucosim.config import scenario
    from pneucosim.cosim import runner
    raw = scenario.read(ROOT / "scenarios/quickstart.yaml").raw
    for item in (f"master.step={H}", f"master.stop_time={n * H}", f"metrics.transient={n * H / 2}",
                 f"output.interval={every * H}"):
        raw = scenario.apply_override(raw, item)
    result = runner.run(scenario.parse(raw), Path(folder), plot=False, fmu_dir=Path(fmu_dir))
    status = Path("/proc/self/status").read_text()
    hwm = int(next(line.split()[1] for line in status.splitlines() if line.startswith("VmHWM:")))
    rows = sum(1 for _ in open(Path(folder) / "trace.csv")) - 1
    print(json.dumps({"vmhwm_kb": hwm, "ru_maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                      "steps": result.metrics["steps"], "rows": rows, "wall_s": result.metrics["wall_time_s"]}))


def measure(n, every, folder, fmu_dir):
    out = subprocess.run([sys.executable, __file__, "--child", str(n), "--every", str(every), "--folder",
                          str(folder), "--fmu-dir", str(fmu_dir)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--factor", type=int, default=10)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--child", type=int)
    ap.add_argument("--folder")
    ap.add_argument("--fmu-dir")
    args = ap.parse_args()
    if args.child:
        return child(args.child, args.every, args.folder, args.fmu_dir)
    from pneucosim.builtin import kinds
    with tempfile.TemporaryDirectory() as tmp:
        fmu_dir = Path(tmp) / "fmus"
        kinds.build_all(fmu_dir, kind="python", standalone=None)
        small = measure(args.steps, args.every, Path(tmp) / "a", fmu_dir)
        large = measure(args.factor * args.steps, args.every, Path(tmp) / "b", fmu_dir)
    print(f"quickstart at h = {H:g}, metrics every step, a trace row every {args.every} steps; fresh process each")
    print("| steps | trace rows | peak RSS VmHWM [MB] | ru_maxrss [MB] | run [s] |")
    print("|---|---|---|---|---|")
    for r in (small, large):
        print(f"| {r['steps']} | {r['rows']} | {r['vmhwm_kb'] / 1024:.1f} | {r['ru_maxrss_kb'] / 1024:.1f} | {r['wall_s']:.0f} |")
    print(f"ratio peak RSS {large['steps']} / {small['steps']} steps: VmHWM {large['vmhwm_kb'] / small['vmhwm_kb']:.3f}, "
          f"ru_maxrss {large['ru_maxrss_kb'] / small['ru_maxrss_kb']:.3f}")


if __name__ == "__main__":
    main()
