"""The `pneucosim` command: parses arguments, delegates, maps errors to exit codes.

Exit codes: 0 success, 1 simulation failure (partial results kept), 2 bad input, 130 interrupted.
User mistakes get one line on stderr, never a traceback.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import BuildError, ScenarioError, SimulationError

SUMMARY = ("max_abs_error_after_transient", "rms_error_after_transient", "tv_u_per_s",
           "s_sign_change_rate", "max_abs_S_over_delta", "chattering", "steps", "wall_time_s")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pneucosim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    run = sub.add_parser("run", help="co-simulate a scenario and write its results folder")
    run.add_argument("scenario", type=Path)
    run.add_argument("--out", type=Path, help="results folder (default results/<name>/)")
    run.add_argument("--no-plot", action="store_true", help="do not write figure.png")
    _common(run)
    val = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    val.add_argument("scenario", type=Path)
    _common(val)
    build = sub.add_parser("build", help="build the built-in FMUs into build/fmus/")
    build.add_argument("--out", type=Path, help="target folder (default build/fmus or $PNEUCOSIM_FMU_DIR)")
    build.add_argument("--force", action="store_true", help="rebuild even when the sources are unchanged")
    build.add_argument("--standalone", action=argparse.BooleanOptionalAction, default=True,
                       help="make the linux64 binaries load in non-Python FMI hosts (default; see docs/interop.md)")
    build.add_argument("--quiet", action="store_true")
    ssp = sub.add_parser("export-ssp", help="write the scenario's system as an SSP 1.0 archive (docs/ssp.md)")
    ssp.add_argument("scenario", type=Path)
    ssp.add_argument("-o", "--out", type=Path, help="archive to write (default <name>.ssp)")
    _common(ssp)
    return p


def _common(p):
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path, e.g. master.step=1e-4 or controller.delta=0.5")
    p.add_argument("--fmu-dir", type=Path, help="where built-in FMUs are built and cached")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"pneucosim: error: {exc}", file=sys.stderr)
        return 2
    except (SimulationError, BuildError) as exc:
        print(f"pneucosim: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("pneucosim: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # e.g. an output folder that cannot be written
        print(f"pneucosim: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2


def cmd_run(args) -> int:
    from . import runner, scenario
    s = scenario.read(args.scenario, args.overrides)
    out = args.out or Path("results") / s.name
    try:
        result = runner.run(s, out, plot=not args.no_plot, quiet=args.quiet, fmu_dir=args.fmu_dir)
    except SimulationError as exc:
        raise SimulationError(f"{exc} (partial results in {out}/)") from None
    if not args.quiet:
        print(f"{s.name}: {result.metrics['steps']} steps in {result.metrics['wall_time_s']:.2f} s -> {out}/")
        for key in SUMMARY[:-2]:
            if key in result.metrics:
                value = result.metrics[key]
                print(f"  {key:32s} {value:.6g}" if not isinstance(value, bool) else f"  {key:32s} {value}")
    return 0


def cmd_validate(args) -> int:
    from . import scenario, system
    s = scenario.read(args.scenario, args.overrides)
    plan = system.plan(s, args.fmu_dir)
    if not args.quiet:
        print(f"{args.scenario}: ok ({len(plan.infos)} instances, {len(s.connections)} connections, "
              f"{len(s.events)} events, order {' -> '.join(plan.order)})")
    return 0


def cmd_build(args) -> int:
    from . import fmus
    for path in fmus.build_all(args.out, force=args.force, standalone=args.standalone):
        if not args.quiet:
            print(path)
    return 0


def cmd_export_ssp(args) -> int:
    from . import scenario, ssp
    s = scenario.read(args.scenario, args.overrides)
    out = ssp.export(s, args.out or Path(f"{s.name}.ssp"), args.fmu_dir)
    if not args.quiet:
        print(f"{out} (SSP 1.0, valid against the schemas)")
    return 0


COMMANDS = {"run": cmd_run, "validate": cmd_validate, "build": cmd_build, "export-ssp": cmd_export_ssp}


if __name__ == "__main__":
    sys.exit(main())
