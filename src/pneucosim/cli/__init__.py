"""The `pneucosim` command: parses arguments, delegates to the Python API (api/), maps errors to exit codes.

What `pneucosim --help` says is parser.DESCRIPTION, written for the user; parser.py holds the options.

Exit codes: 0 success, 1 simulation failure (partial results kept; also a study or sweep in which some
pair, row, step or point failed: its results are written and one line counts the failures), 2 bad
input, 130 interrupted, 141 the reader of stdout went away. User mistakes get one line on stderr,
never a traceback.
"""
from __future__ import annotations

import atexit
import json
import os
import sys
import warnings
from pathlib import Path

from .. import api
from ..config import overrides
from ..config.options import line as _line
from ..cosim.results import NO_UNIT
from ..errors import BuildError, OutputExistsError, ScenarioError, SimulationError, describe
from .parser import parser

MAX_STEPS = 1000  # --steps: a study of more steps than this is a typo, not a plan
SUMMARY = ("max_abs_error_after_transient", "rms_error_after_transient", "tv_u_per_s",
           "s_sign_change_rate", "max_abs_S_over_delta", "chattering", "steps", "wall_time_s")


def main(argv=None) -> int:
    warnings.formatwarning = lambda message, *rest, **kw: f"pneucosim: warning: {message}\n"  # one line each
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error, already printed on one line (2)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:  # an existing output is refused in the command line's words
        text = exc.cli_message() if isinstance(exc, OutputExistsError) else exc
        print(f"pneucosim: error: {_line(text)}", file=sys.stderr)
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
    from ..analysis.studies import study
    return study.parse_steps(text, limit=MAX_STEPS)


def _failures(failed: int, total: int, what: str, where: str) -> int:
    """0, or 1 after one line on stderr counting the failed pairs, rows, steps or points of a study."""
    if failed:
        print(f"pneucosim: {failed} of {total} {what} failed; {where}", file=sys.stderr)
    return 1 if failed else 0


def _sets(args) -> dict:
    """The --set KEY=VALUE items as {key: value} (values read as YAML)."""
    return dict(overrides.parse_override(item) for item in args.overrides)


def _scenario(args):
    """The scenario file with its --set items applied; a sweep file given to a scenario command is named
    as one."""
    try:
        return api.load(args.scenario, _sets(args))
    except ScenarioError:
        from ..sweeps import spec
        if spec.is_sweep_file(args.scenario):
            raise ScenarioError(f"{args.scenario}: this is a sweep file (base, grid), not a scenario: use "
                                f"pneucosim sweep {args.scenario}") from None
        raise


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def _kinds(manifest) -> str:
    """'native FMUs, compiled loop': which FMU kind and which master loop ran (manifest.json)."""
    names = {"native": "native", "pythonfmu": "pythonfmu", "python": "pythonfmu"}
    found = sorted({names.get(f["kind"], f["kind"] or "other") for f in manifest["fmus"].values()})
    return f"{' + '.join(found)} FMUs, {manifest.get('loop') or 'no'} loop"


def cmd_run(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / s.name
    try:
        result = api.run(s, out=out, overwrite=args.overwrite, plot=not args.no_plot, progress=not args.quiet, fmu_dir=args.fmu_dir)
    except SimulationError as exc:
        raise SimulationError(f"{exc} (partial results in {out}/)") from None
    if not args.quiet:
        m = result.metrics
        print(f"{s.name}: {m['steps']} steps in {m['wall_time_s']:.2f} s ({_kinds(result.manifest)}) -> {out}/")
        if result.manifest.get("loop") == "python":  # slower; say why (docs/performance.md#the-compiled-loop)
            from ..cosim import kernel
            print(f"  {'loop':32s} python ({kernel.available()[1]})")
        units = result.manifest.get("metric_units", {})
        for key in SUMMARY[:-2]:
            if key in m:
                unit = f" {units[key]}" if units.get(key) not in (None, NO_UNIT) else ""  # a ratio: none
                print(f"  {key:32s} {m[key]:.6g}{unit}" if not isinstance(m[key], bool) else f"  {key:32s} {m[key]}")
    if stop := result.stopped_by:  # an FMU ended the run early (not a failure): said even with --quiet
        print(f"pneucosim: {stop['instance']} asked to stop the simulation at t = {stop['time']:.9g} s", file=sys.stderr)
    return 0


def cmd_validate(args) -> int:
    s = _scenario(args)
    plan = api.validate(s, fmu_dir=args.fmu_dir)
    if not args.quiet:
        print(f"{args.scenario}: ok ({_plural(len(plan.infos), 'instance')}, {_plural(len(s.connections), 'connection')}, "
              f"{_plural(len(s.events), 'event')}, order {' -> '.join(plan.order)})")
    return 0


KIND_WORDS = {"native": "native FMUs (C, FMI {fmi}.0)",
              "python": "pythonfmu FMUs (FMI 2.0; the models' Python runs in an embedded CPython, slower)"}


def cmd_build(args) -> int:
    from ..analysis.theory import deadtime
    from .. import toolchain
    from ..cosim import kernel
    from ..builtin import kinds
    kind = kinds.build_kind("python" if args.pythonfmu else "native" if args.native else "auto", args.fmi)
    paths = api.build(args.out, kind=kind, force=args.force, standalone=args.standalone, fmi=args.fmi)
    if not args.quiet:
        print(f"{KIND_WORDS[kind].format(fmi=args.fmi)} in {paths[0].parent}/:")
        print("\n".join(f"  {p}" for p in paths))
    for what, source, (compiled, why) in (("loop", kernel.SOURCE, kernel.available()),
                                          ("recursion", deadtime.RECURSION, deadtime.available())):
        if not args.quiet:
            print(f"compiled {what}: {toolchain.library_path(source)}" if compiled
                  else f"compiled {what} not available ({why}): the Python one is used")
    return 0


def cmd_sweep(args) -> int:
    from ..sweeps import spec as sweep_spec
    spec = sweep_spec.read(args.sweep)
    name = spec.name
    out = args.out or Path("results") / name
    try:
        done = api.sweep(spec, out=out, overwrite=args.overwrite, resume=args.resume, workers=args.workers,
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
    from ..analysis.studies import design
    s = _scenario(args)
    algorithms = api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,)
    rows = api.design(s, args.steps, algorithms=algorithms, dead_times=args.dead_times, margin=args.margin,
                      verify=args.verify, progress=not args.quiet, fmu_dir=args.fmu_dir)
    if args.json:
        print(json.dumps(rows, indent=1))
    elif not args.quiet:
        print("\n".join(design.table(rows, _controller_units(s, args.fmu_dir))))
    first = rows.failed[0]["error"] if rows.failed else ""
    return _failures(len(rows.failed), len(rows), "rows", "see the JSON" if args.json else f"the first: {first}"
                     if args.quiet else "listed above")


def cmd_laws(args) -> int:  # the study and its files: analysis/studies/lawstudy.py
    from ..analysis.studies import lawstudy
    s = _scenario(args)
    out = args.out or Path("results") / f"{s.name}-laws"
    done = api.laws(s, _steps(args.steps), algorithms=api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,),
                    dead_times=args.dead_times, out=out, overwrite=args.overwrite, progress=not args.quiet,
                    fmu_dir=args.fmu_dir, command=" ".join(["pneucosim", *sys.argv[1:]]))
    if args.json:
        print(json.dumps({"rows": done.rows, "orders": done.orders}, indent=1))
    elif not args.quiet:
        print("\n".join(lawstudy.table(done.rows, done.orders)) + f"\n-> {out}/")
    return 0


def cmd_valves(args) -> int:
    algorithms = api.ALGORITHMS if args.algorithm == "both" else (args.algorithm,)
    out = args.out or Path("results") / "valves"
    rows = api.valves(args.scenarios, args.steps, algorithms=algorithms, margin=args.margin, set=_sets(args), out=out,
                      overwrite=args.overwrite, workers=args.workers, fmu_dir=args.fmu_dir, progress=not args.quiet,
                      command=" ".join(["pneucosim", *sys.argv[1:]]))
    if not args.quiet:
        print((out / "report.md").read_text())
    failed = [r for r in rows if r["status"] != "ok"]
    return _failures(len(failed), len(rows), "pairs", f"see {out / 'report.md'}")


def cmd_reference(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / f"{s.name}-reference"
    result = api.reference(s, out=out, overwrite=args.overwrite, interval=args.interval, plot=not args.no_plot,
                           progress=not args.quiet, fmu_dir=args.fmu_dir)
    print(f"{s.name}: reference solved on {len(result.t)} points -> {out}/ (max |e| {abs(result.e).max():.6g} "
          f"{_controller_units(s, args.fmu_dir)['e']})") if not args.quiet else None
    return 0


def cmd_convergence(args) -> int:
    s = _scenario(args)
    out = args.out or Path("results") / f"{s.name}-convergence"
    conv = api.convergence(s, _steps(args.steps), out=out, overwrite=args.overwrite, progress=not args.quiet,
                           fmu_dir=args.fmu_dir)
    print(f"{s.name}: fitted order {conv.order:.3f} over h = {conv.steps[0]:g} .. {conv.steps[-1]:g} s -> {out}/") \
        if not args.quiet else None
    return _failures(len(conv.failed), len(conv.steps), "steps", f"see {out / 'convergence.csv'} (status, error)")


def cmd_export_ssp(args) -> int:
    s = _scenario(args)
    out = api.export_ssp(s, args.out or Path(f"{s.name}.ssp"), overwrite=args.overwrite, fmu_dir=args.fmu_dir)
    print(f"{out} (SSP 1.0, valid against the schemas)") if not args.quiet else None
    return 0


def _controller_units(s, fmu_dir) -> dict:
    """{"delta", "e", "S"} -> the unit of the scenario's controller variable, as its FMU declares it."""
    from ..analysis.studies.report import controller_units
    from ..cosim import system
    return controller_units(system.plan(s, fmu_dir))


def cmd_schema(args) -> int:
    print(json.dumps(api.schema(args.kind), indent=2))
    return 0


COMMANDS = {"schema": cmd_schema, "run": cmd_run, "validate": cmd_validate, "build": cmd_build, "sweep": cmd_sweep,
            "export-ssp": cmd_export_ssp, "boundary": cmd_boundary, "design": cmd_design, "reference": cmd_reference,
            "convergence": cmd_convergence, "laws": cmd_laws, "valves": cmd_valves}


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
