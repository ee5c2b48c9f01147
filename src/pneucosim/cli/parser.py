"""The argument tree of the `pneucosim` command: every command, its options and their help.

What `pneucosim --help` says is DESCRIPTION, written for the user.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ..config.options import Parser as _Parser
from ..config.options import interval as _interval
from ..config.options import workers as _workers

DESCRIPTION = """Co-simulate sampled-data sliding mode control of a pneumatic servo (Song & Ishida 1997) with FMI.
Start with `pneucosim run scenarios/quickstart.yaml`; `pneucosim COMMAND --help` tells each command's
options, docs/cli.md all of them. Every command is also a Python function: `help(pneucosim)`."""
def parser() -> argparse.ArgumentParser:
    from .. import __version__
    p = _Parser(prog="pneucosim", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"pneucosim {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)
    run = sub.add_parser("run", help="co-simulate a scenario and write its results folder")
    run.add_argument("scenario", type=Path)
    run.add_argument("--out", type=Path, metavar="DIR", help="results folder (default results/<name>/)")
    run.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    run.add_argument("--no-plot", action="store_true", help="do not write figure.png")
    common(run)
    val = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    val.add_argument("scenario", type=Path)
    common(val)
    build = sub.add_parser("build", help="build the built-in FMUs of the default kind (into the FMU cache, or --out DIR)")
    build.add_argument("--out", type=Path, metavar="DIR", help="target folder (default $PNEUCOSIM_FMU_DIR, else fmus/ in the user cache)")
    build.add_argument("--force", action="store_true", help="rebuild even when the sources are unchanged")
    which = build.add_mutually_exclusive_group()
    which.add_argument("--native", action="store_true",
                       help="native FMUs in C: no Python on the target (the default where a C compiler exists)")
    which.add_argument("--pythonfmu", action="store_true",
                       help="pythonfmu FMUs instead (slower: the models' Python runs in an embedded CPython; docs/fmu-kinds.md)")
    build.add_argument("--standalone", action=argparse.BooleanOptionalAction, default=True,
                       help="with --pythonfmu: linux64 binaries that load in non-Python FMI hosts (default; docs/loader.md)")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version of native FMUs (default 2)")
    build.add_argument("--quiet", action="store_true")
    sweep = sub.add_parser("sweep", help="run a grid of scenarios (a sweep file) into an SQLite store")
    sweep.add_argument("sweep", type=Path, metavar="SWEEP.yaml")
    sweep.add_argument("--out", type=Path, metavar="DIR", help="sweep folder (default results/<name>/)")
    sweep.add_argument("--workers", type=_workers, metavar="N", help="worker processes (default: the number of cores)")
    sweep.add_argument("--scheduler", metavar="local|ADDRESS",
                       help="run on Dask: 'local' starts a LocalCluster, else the address of a running scheduler")
    sweep.add_argument("--resume", action="store_true", help="continue the store in --out: run only missing points")
    sweep.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    sweep.add_argument("--fmu-dir", type=Path, metavar="DIR", help="where built-in FMUs are built and cached")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    _studies(sub)
    ssp = sub.add_parser("export-ssp", help="write the scenario's system as an SSP 1.0 archive (docs/ssp.md)")
    ssp.add_argument("scenario", type=Path)
    ssp.add_argument("-o", "--out", type=Path, metavar="FILE", help="archive to write (default <name>.ssp)")
    ssp.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    common(ssp)
    sch = sub.add_parser("schema", help="print the JSON Schema of the scenario or sweep format (schemas/)")
    sch.add_argument("kind", nargs="?", default="scenario", choices=("scenario", "sweep"))
    return p


def _studies(sub):
    """The analyses: boundary, design, laws, valves, reference and convergence."""
    bnd = sub.add_parser("boundary", help="measure delta_min(h) by bisection beside the theory (report.md)")
    bnd.add_argument("scenario", type=Path)
    bnd.add_argument("--steps", required=True, metavar="STEPS", help="LO:HI:N log-spaced steps, or a list like 1e-5,1e-4")
    bnd.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    bnd.add_argument("--out", type=Path, metavar="DIR", help="folder (default results/<name>-boundary/)")
    bnd.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    bnd.add_argument("--workers", type=_workers, metavar="N", help="worker processes (default: the number of cores; 1 runs in this process)")
    bnd.add_argument("--scheduler", metavar="local|ADDRESS",
                     help="run the trials on Dask: 'local' starts a LocalCluster, else the address of a running scheduler")
    bnd.add_argument("--resume", action="store_true",
                     help="continue the study in --out: finished pairs and stored trials are not run again")
    bnd.add_argument("--dead-times", metavar="LIST",
                     help="plant dead times to study, seconds or multiples of h: 0,0.25h,0.5h,1h,2h")
    common(bnd)
    des = sub.add_parser("design", help="recommend delta for each step and dead time from the theory (no co-simulation)")
    des.add_argument("scenario", type=Path)
    des.add_argument("--steps", required=True, metavar="STEPS", help="LO:HI:N log-spaced steps, or a list like 1e-4,1e-3")
    des.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    des.add_argument("--dead-times", metavar="LIST", help="plant dead times, seconds or multiples of h: 0,0.5h,1h")
    des.add_argument("--margin", type=float, default=1.2, metavar="M", help="recommended delta = margin * delta_min (>= 1, default 1.2)")
    des.add_argument("--verify", action="store_true", help="co-simulate each recommendation and report the measured error")
    des.add_argument("--json", action="store_true", help="print a JSON array, one object per row")
    common(des)
    laws = sub.add_parser("laws", help="compare the control laws over h, couplings and dead times")
    laws.add_argument("scenario", type=Path)
    laws.add_argument("--steps", required=True, metavar="STEPS", help="LO:HI:N log-spaced steps, or a list like 1e-4,1e-3")
    laws.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    laws.add_argument("--dead-times", metavar="LIST", default="0,0.5h",
                      help="plant dead times, seconds or multiples of h (default 0,0.5h)")
    laws.add_argument("--out", type=Path, metavar="DIR", help="folder (default results/<name>-laws/)")
    laws.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    laws.add_argument("--json", action="store_true", help="print the rows and the fitted orders as JSON")
    common(laws)
    vlv = sub.add_parser("valves", help="the rig's delta_min(h) per valve class beside the idealised plant")
    vlv.add_argument("scenarios", type=Path, nargs="+", metavar="SCENARIO", help="one scenario per valve class (scenarios/rig_step_*.yaml)")
    vlv.add_argument("--steps", required=True, metavar="STEPS", help="LO:HI:N log-spaced steps, or a list like 1e-5,1e-3")
    vlv.add_argument("--algorithm", choices=("gauss-seidel", "jacobi", "both"), default="both")
    vlv.add_argument("--margin", type=float, default=1.1, metavar="M", help="the error runs' delta = margin * delta_min (default 1.1)")
    vlv.add_argument("--out", type=Path, metavar="DIR", help="folder (default results/valves/)")
    vlv.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    vlv.add_argument("--workers", type=_workers, metavar="N", help="worker processes (default: the number of cores)")
    common(vlv)
    ref = sub.add_parser("reference", help="solve the loop in continuous time (no sampling) with scipy")
    ref.add_argument("scenario", type=Path)
    ref.add_argument("--out", type=Path, metavar="DIR", help="folder (default results/<name>-reference/)")
    ref.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    ref.add_argument("--interval", type=_interval, metavar="DT", help="output interval (default output.interval or 1 ms)")
    ref.add_argument("--no-plot", action="store_true")
    common(ref)
    conv = sub.add_parser("convergence", help="error of the co-simulation against the reference over h")
    conv.add_argument("scenario", type=Path)
    conv.add_argument("--steps", required=True, metavar="STEPS", help="LO:HI:N log-spaced steps, or a list; each must divide the largest")
    conv.add_argument("--out", type=Path, metavar="DIR", help="folder (default results/<name>-convergence/)")
    conv.add_argument("--overwrite", action="store_true", help="replace an existing --out folder whole")
    common(conv)


def common(p):
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path, e.g. master.step=1e-4 or controller.delta=0.5")
    p.add_argument("--fmu-dir", type=Path, metavar="DIR", help="where built-in FMUs are built and cached")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
