"""The `pneucosim` command: parses arguments, delegates to the Python API (api.py), maps errors to exit codes.

Exit codes: 0 success, 1 simulation failure (partial results kept; also a study or sweep in which some
pair, row, step or point failed: its results are written and one line counts the failures), 2 bad
input, 130 interrupted, 141 the reader of stdout went away. User mistakes get one line on stderr,
never a traceback.
"""
from __future__ import annotations

import argparse
import atexit
import json
import os
import sys
import warnings
from pathlib import Path

from . import api
from .config import overrides
from .config.options import Parser as _Parser
from .config.options import interval as _interval
from .config.options import line as _line
from .config.options import workers as _workers
from .errors import BuildError, ScenarioError, SimulationError, describe

MAX_STEPS = 1000  # --steps: a study of more steps than this is a typo, not a plan
SUMMARY = ("max_abs_error_after_transient", "rms_error_after_transient", "tv_u_per_s",
           "s_sign_change_rate", "max_abs_S_over_delta", "chattering", "steps", "wall_time_s")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pneucosim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    run = sub.add_parser("run", help="co-simulate a scenario and write its results folder")
    run.add_argument("scenario", type=Path)
    run.add_argument("--out", type=Path, help="results folder (default results/<name>/)")
    run.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    run.add_argument("--no-plot", action="store_true", help="do not write figure.png")
    _common(run)
    val = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    val.add_argument("scenario", type=Path)
    _common(val)
    build = sub.add_parser("build", help="build the built-in FMUs (into the FMU cache, or --out DIR)")
    build.add_argument("--out", type=Path, help="target folder (default $PNEUCOSIM_FMU_DIR, else fmus/ in the user cache)")
    build.add_argument("--force", action="store_true", help="rebuild even when the sources are unchanged")
    build.add_argument("--standalone", action=argparse.BooleanOptionalAction, default=True,
                       help="pythonfmu FMUs whose linux64 binaries load in non-Python FMI hosts (default; docs/interop.md)")
    build.add_argument("--native", action="store_true", help="native FMUs in C: no Python on the target (docs/interop.md)")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of --native FMUs (default 2)")
    build.add_argument("--quiet", action="store_true")
    sweep = sub.add_parser("sweep", help="run a grid of scenarios (a sweep file) into an SQLite store")
    sweep.add_argument("sweep", type=Path, metavar="SWEEP.yaml")
    sweep.add_argument("--out", type=Path, help="sweep folder (default results/<name>/)")
    sweep.add_argument("--workers", type=_workers, help="worker processes (default: the number of cores)")
    sweep.add_argument("--scheduler", metavar="local|ADDRESS",
                       help="run on Dask: 'local' starts a LocalCluster, else the address of a running scheduler")
    sweep.add_argument("--resume", action="store_true", help="continue the store in --out: run only missing points")
    sweep.add_argument("--fmu-dir", type=Path, help="where built-in FMUs are built and cached")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    bnd = sub.add_parser("boundary", help="measure delta_min(h) by bisection beside the theory (report.md)")
    bnd.add_argument("scenario", type=Path)
    bnd.add_argument("--steps", required=True, help="LO:HI:N log-spaced steps, or a list like 1e-5,1e-4")
    bnd.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    bnd.add_argument("--out", type=Path, help="folder (default results/<name>-boundary/)")
    bnd.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    bnd.add_argument("--workers", type=_workers, help="worker processes (default: the number of cores; 1 runs in this process)")
    bnd.add_argument("--scheduler", metavar="local|ADDRESS",
                     help="run the trials on Dask: 'local' starts a LocalCluster, else the address of a running scheduler")
    bnd.add_argument("--resume", action="store_true",
                     help="continue the study in --out: finished pairs and stored trials are not run again")
    bnd.add_argument("--dead-times", metavar="LIST",
                     help="plant dead times to study, seconds or multiples of h: 0,0.25h,0.5h,1h,2h")
    _common(bnd)
    des = sub.add_parser("design", help="recommend delta for each step and dead time from the theory (no co-simulation)")
    des.add_argument("scenario", type=Path)
    des.add_argument("--steps", required=True, help="LO:HI:N log-spaced steps, or a list like 1e-4,1e-3")
    des.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    des.add_argument("--dead-times", metavar="LIST", help="plant dead times, seconds or multiples of h: 0,0.5h,1h")
    des.add_argument("--margin", type=float, default=1.2, help="recommended delta = margin * delta_min (>= 1, default 1.2)")
    des.add_argument("--verify", action="store_true", help="co-simulate each recommendation and report the measured error")
    des.add_argument("--json", action="store_true", help="print a JSON array, one object per row")
    _common(des)
    from .analysis.studies import lawstudy  # the laws study's options live beside it
    lawstudy.add_arguments(sub.add_parser("laws", help="compare the control laws over h, couplings and dead times"), _common)
    ref = sub.add_parser("reference", help="solve the loop in continuous time (no sampling) with scipy")
    ref.add_argument("scenario", type=Path)
    ref.add_argument("--out", type=Path, help="folder (default results/<name>-reference/)")
    ref.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    ref.add_argument("--interval", type=_interval, help="output interval (default output.interval or 1 ms)")
    ref.add_argument("--no-plot", action="store_true")
    _common(ref)
    conv = sub.add_parser("convergence", help="error of the co-simulation against the reference over h")
    conv.add_argument("scenario", type=Path)
    conv.add_argument("--steps", required=True, help="LO:HI:N log-spaced steps, or a list; each must divide the largest")
    conv.add_argument("--out", type=Path, help="folder (default results/<name>-convergence/)")
    conv.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    _common(conv)
    ssp = sub.add_parser("export-ssp", help="write the scenario's system as an SSP 1.0 archive (docs/ssp.md)")
    ssp.add_argument("scenario", type=Path)
    ssp.add_argument("-o", "--out", type=Path, help="archive to write (default <name>.ssp)")
    _common(ssp)
    sch = sub.add_parser("schema", help="print the JSON Schema of the scenario or sweep format (schemas/)")
    sch.add_argument("kind", nargs="?", default="scenario", choices=("scenario", "sweep"))
    return p


def _common(p):
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path, e.g. master.step=1e-4 or controller.delta=0.5")
    p.add_argument("--fmu-dir", type=Path, help="where built-in FMUs are built and cached")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")


def main(argv=None) -> int:
    warnings.formatwarning = lambda message, *rest, **kw: f"pneucosim: warning: {message}\n"  # one line each
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error, already printed on one line (2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"pneucosim: error: {_line(exc)}", file=sys.stderr)
        return 2
    except (SimulationError, BuildError) as exc:
        print(f"pneucosim: failed: {_line(describe(exc))}", file=sys.stderr)  # no Python class names
        return 1
    except KeyboardInterrupt:
        print("pneucosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`pneucosim design ... --json | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:  # e.g. an output folder that cannot be written
        where = f"{exc.filename}: " if exc.filename else ""
        print(_line(f"pneucosim: error: {where}{exc.strerror or exc}"), file=sys.stderr)
        return 2


def _steps(text: str) -> list[float]:
    """--steps LO:HI:N or a list: at most MAX_STEPS finite steps (study.parse_steps)."""
    from .analysis.studies import study
    return study.parse_steps(text, limit=MAX_STEPS)


def _failures(failed: int, total: int, what: str, where: str) -> int:
    """0, or 1 after one line on stderr counting the failed pairs, rows, steps or points of a study."""
    if failed:
        print(f"pneucosim: {failed} of {total} {what} failed; {where}", file=sys.stderr)
    return 1 if failed else 0


def _scenario(args):
    """The scenario file with its --set KEY=VALUE items applied (values read as YAML)."""
    return api.load(args.scenario, dict(overrides.parse_override(item) for item in args.overrides))


def cmd_run(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / s.name
    try:
        result = api.run(s, out=out, overwrite=args.overwrite, plot=not args.no_plot, progress=not args.quiet, fmu_dir=args.fmu_dir)
    except SimulationError as exc:
        raise SimulationError(f"{exc} (partial results in {out}/)") from None
    if not args.quiet:
        print(f"{s.name}: {result.metrics['steps']} steps in {result.metrics['wall_time_s']:.2f} s -> {out}/")
        if result.manifest.get("loop") == "python":  # slower; say why (docs/performance.md#the-compiled-loop)
            from .cosim import kernel
            print(f"  {'loop':32s} python ({kernel.available()[1]})")
        for key in SUMMARY[:-2]:
            if key in result.metrics:
                value = result.metrics[key]
                print(f"  {key:32s} {value:.6g}" if not isinstance(value, bool) else f"  {key:32s} {value}")
    if stop := result.stopped_by:  # an FMU ended the run early (not a failure): said even with --quiet
        print(f"pneucosim: {stop['instance']} asked to stop the simulation at t = {stop['time']:.9g} s", file=sys.stderr)
    return 0


def cmd_validate(args) -> int:
    s = _scenario(args)
    plan = api.validate(s, fmu_dir=args.fmu_dir)
    if not args.quiet:
        print(f"{args.scenario}: ok ({len(plan.infos)} instances, {len(s.connections)} connections, "
              f"{len(s.events)} events, order {' -> '.join(plan.order)})")
    return 0


def cmd_build(args) -> int:
    from .analysis.theory import deadtime
    from .cosim import kernel, native
    for path in api.build(args.out, force=args.force, standalone=args.standalone, native=args.native, fmi=args.fmi):
        print(path) if not args.quiet else None
    for what, source, (compiled, why) in (("loop", kernel.SOURCE, kernel.available()),
                                          ("recursion", deadtime.RECURSION, deadtime.available())):
        if not args.quiet:
            print(native.library_path(source) if compiled else f"compiled {what} not available ({why}): the Python one is used")
    return 0


def cmd_sweep(args) -> int:
    from .sweeps import spec as sweep_spec
    spec = sweep_spec.read(args.sweep)
    name = spec.name
    out = args.out or Path("results") / name
    try:
        done = api.sweep(spec, out=out, resume=args.resume, workers=args.workers,
                         scheduler=args.scheduler, progress=not args.quiet, fmu_dir=args.fmu_dir)
    except KeyboardInterrupt:
        print(f"pneucosim: interrupted; the finished points are in {out}/sweep.db and sweep.csv, "
              f"continue with --resume", file=sys.stderr)
        return 130
    if not args.quiet:
        c = done.counts
        print(f"{name}: {done.total} points ({c['ok']} ok, {c['failed']} failed, {c['diverged']} diverged), "
              f"{done.ran} run in {done.wall_time_s:.1f} s -> {out}/")
    return _failures(len(done.failed), done.total, "points", f"see {out / 'sweep.csv'} (status, error)")


def cmd_boundary(args) -> int:
    s = _scenario(args)
    steps = _steps(args.steps)
    algorithms = api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,)
    out = args.out or Path("results") / f"{s.name}-boundary"
    result = api.boundary(s, steps, algorithms=algorithms, out=out, overwrite=args.overwrite, resume=args.resume,
                          workers=args.workers, scheduler=args.scheduler, progress=not args.quiet,
                          fmu_dir=args.fmu_dir, dead_times=args.dead_times)
    if not args.quiet:
        print((out / "report.md").read_text())
    return _failures(len(result.failed), len(result.rows), "pairs", f"see {out / 'report.md'}")


def cmd_design(args) -> int:
    from .analysis.studies import design
    s = _scenario(args)
    algorithms = api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,)
    rows = api.design(s, args.steps, algorithms=algorithms, dead_times=args.dead_times, margin=args.margin,
                      verify=args.verify, fmu_dir=args.fmu_dir)
    if args.json:
        print(json.dumps(rows, indent=1))
    elif not args.quiet:
        print("\n".join(design.table(rows)))
    first = rows.failed[0]["error"] if rows.failed else ""
    return _failures(len(rows.failed), len(rows), "rows", "see the JSON" if args.json else f"the first: {first}"
                     if args.quiet else "listed above")


def cmd_laws(args) -> int:  # the study, its folder and its output: analysis/studies/lawstudy.py
    from .analysis.studies import lawstudy
    return lawstudy.command(args, _scenario(args), _steps(args.steps), api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,))


def cmd_reference(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / f"{s.name}-reference"
    result = api.reference(s, out=out, overwrite=args.overwrite, interval=args.interval, plot=not args.no_plot, fmu_dir=args.fmu_dir)
    print(f"{s.name}: reference solved on {len(result.t)} points -> {out}/ (max |e| {abs(result.e).max():.6g})") \
        if not args.quiet else None
    return 0


def cmd_convergence(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / f"{s.name}-convergence"
    conv = api.convergence(s, _steps(args.steps), out=out, overwrite=args.overwrite, fmu_dir=args.fmu_dir)
    print(f"{s.name}: fitted order {conv.order:.3f} over h = {conv.steps[0]:g} .. {conv.steps[-1]:g} -> {out}/") \
        if not args.quiet else None
    return _failures(len(conv.failed), len(conv.steps), "steps", f"see {out / 'convergence.csv'} (status, error)")


def cmd_export_ssp(args) -> int:
    s = _scenario(args)
    out = api.export_ssp(s, args.out or Path(f"{s.name}.ssp"), fmu_dir=args.fmu_dir)
    print(f"{out} (SSP 1.0, valid against the schemas)") if not args.quiet else None
    return 0


def cmd_schema(args) -> int:
    print(json.dumps(api.schema(args.kind), indent=2))
    return 0


COMMANDS = {"schema": cmd_schema, "run": cmd_run, "validate": cmd_validate, "build": cmd_build, "sweep": cmd_sweep,
            "export-ssp": cmd_export_ssp, "boundary": cmd_boundary, "design": cmd_design, "reference": cmd_reference,
            "convergence": cmd_convergence, "laws": cmd_laws}


def entry():
    """The console script: main(), and after Ctrl-C an immediate exit 130. An interrupt that landed in
    an FMU's Python code can leave the embedded FMU state so that the interpreter's final garbage
    collection crashes (seen as exit -11), so the process leaves without it, after the exit handlers."""
    code = main()
    if code == 130:
        sys.stdout.flush(), sys.stderr.flush()
        atexit._run_exitfuncs()
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    entry()
