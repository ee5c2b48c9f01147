"""Wall time of the rig theory (analysis/theory/rig.py, theory_for) before and after its speed-up, in one run:

    python bench/rig_theory_speed.py [--before REV] [--repeat R]

    table      `python docs/rig_tables.py theory`'s 36 cells: theory_for of each (valve, h, coupling) of
               docs/rig-study/valves.csv, in one process after the imports (the sum, and the slowest cell)
    validate   `pneucosim validate scenarios/rig_fig6.yaml` (a new process: the interpreter, the imports, the
               scenario's and the FMUs' checks and the rig's layer warning, which runs theory_for), fastest of R
    its theory the theory_for of that scenario alone (what validate's rig.layer_warning adds), fastest of R
    design     `pneucosim design scenarios/rig_step_slow.yaml --steps 1e-4,1e-3 --algorithm both` (a new
               process; four theory_for, where the cycle binds), fastest of R

"before" is the source tree of REV (default 7a3d907, the last commit before the speed-up), unpacked with
`git archive` into a temporary folder in the installed layout (src/pneucosim with fmu_src/ and schemas/
inside, first on PYTHONPATH) and run by the same Python; "after" is this checkout. Each side runs its table
and validate once untimed first (its compiled helpers and the FMUs are built into the cache then), and both
tables check that their cells agree to 1e-6. Prints before, after and before / after for each row. Another
process on the machine's two cores shows in these figures: run it on a quiet machine.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "rig_fig6.yaml"
COMMANDS = {"validate": ["validate", str(SCENARIO)],
            "design": ["design", str(ROOT / "scenarios" / "rig_step_slow.yaml"), "--steps", "1e-4,1e-3", "--algorithm", "both"]}
HARNESS = r"""
import csv, json, sys, time
from pathlib import Path
import pneucosim
from pneucosim import api
from pneucosim.analysis.theory import rig
root, what = Path(sys.argv[1]), sys.argv[2]
if what == "table":
    rows = [r for r in csv.DictReader((root / "docs/rig-study/valves.csv").open()) if r["status"] == "ok"]
    cells, values = [], []
    for r in rows:
        s = api.load(root / "scenarios" / f"{r['valve']}.yaml")
        t0 = time.perf_counter()
        th = rig.theory_for(s, float(r["h"]), r["algorithm"])
        cells.append(time.perf_counter() - t0)
        values.append([th[k] for k in ("delta_min", "delta_min_sliding", "delta_min_sticking", "delta_min_cycle")])
    names = [f"{r['valve'].removeprefix('rig_step_')} {float(r['h']):g} {r['algorithm']}" for r in rows]
    out = {"cells": cells, "values": values, "names": names}
else:
    s = api.load(sys.argv[3])
    t0 = time.perf_counter()
    rig.theory_for(s)
    out = {"theory": time.perf_counter() - t0}
print(json.dumps({**out, "package": pneucosim.__file__}))
"""


def unpack(rev: str, into: Path) -> Path:
    """REV's src/pneucosim, fmu_src and schemas as an importable tree under `into` (the installed layout)."""
    archive = into / "rev.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "-o", str(archive), rev, "src", "fmu_src", "schemas"], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    package = into / "src" / "pneucosim"
    for name in ("fmu_src", "schemas"):
        shutil.rmtree(package / name, ignore_errors=True)
        shutil.move(str(into / name), str(package / name))
    return into / "src"


def run(path: Path | None, *args) -> tuple[dict | None, float]:
    """(the harness's JSON or None, wall seconds) of one process with `path` first on PYTHONPATH (None: this
    checkout as installed). args[0] a key of COMMANDS: that `python -m pneucosim` command instead of the harness."""
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(path), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    cli = args[0] in COMMANDS
    cmd = [sys.executable, "-m", "pneucosim", *COMMANDS[args[0]]] if cli else [sys.executable, "-c", HARNESS, str(ROOT), *args]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd[:4])} failed:\n{done.stderr[-2000:]}")
    return (None if cli else json.loads(done.stdout.splitlines()[-1])), wall


def measure(path: Path | None, repeat: int) -> dict:
    run(path, "validate")  # untimed: the compiled helpers and the FMUs into the cache
    table, _ = run(path, "table")
    cli = {key: min(run(path, key)[1] for _ in range(repeat)) for key in COMMANDS}
    theory = min(run(path, "one", str(SCENARIO))[0]["theory"] for _ in range(repeat))
    slowest = max(range(len(table["cells"])), key=table["cells"].__getitem__)
    return {"table": sum(table["cells"]), "cell": table["cells"][slowest], "slowest": table["names"][slowest],
            **cli, "theory": theory, "values": table["values"], "package": table["package"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="7a3d907", help="the revision to compare with (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        before = measure(unpack(args.before, Path(tmp)), args.repeat)
        after = measure(None, args.repeat)
    assert Path(before["package"]).is_relative_to(tmp) and not Path(after["package"]).is_relative_to(tmp)
    worst = max(abs(a / b - 1.0) for ra, rb in zip(after["values"], before["values"]) for a, b in zip(ra, rb) if b)
    print(f"rig theory before ({args.before}) and after (this checkout); the 36 cells agree to {worst:.1e}")
    print("| what | before [s] | after [s] | before / after |")
    print("|---|---|---|---|")
    for key, label in (("table", "the 36-cell table (theory_for, sum)"),
                       ("cell", f"its slowest cell (before: {before['slowest']}; after: {after['slowest']})"),
                       ("validate", "`pneucosim validate scenarios/rig_fig6.yaml` (new process)"),
                       ("theory", "its theory_for alone"),
                       ("design", "`pneucosim design scenarios/rig_step_slow.yaml --steps 1e-4,1e-3` (new process)")):
        print(f"| {label} | {before[key]:.3g} | {after[key]:.3g} | {before[key] / after[key]:.1f} |")
    assert worst <= 1e-6, "the cells differ beyond 1e-6"


if __name__ == "__main__":
    main()
