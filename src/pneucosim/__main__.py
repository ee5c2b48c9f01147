"""`python -m pneucosim ...` is the `pneucosim` command."""
import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())
