"""Build the built-in FMUs into build/fmus/ (the same code as `pneucosim build --out build/fmus`).

    python build_fmus.py [--native | --pythonfmu] [--fmi 2|3] [--out DIR] [--force]

`pneucosim run` finds them there with `--fmu-dir build/fmus`; without it, it uses (and fills) the user
cache (docs/cli.md).
"""
import sys

from pneucosim.cli import main

if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(["build", *args, *([] if "--out" in args else ["--out", "build/fmus"])]))
