"""Build the built-in FMUs into build/fmus/ (the same code as `pneucosim build`).

    python build_fmus.py [--out DIR] [--force]
"""
import sys

from pneucosim.cli import main

if __name__ == "__main__":
    sys.exit(main(["build", *sys.argv[1:]]))
