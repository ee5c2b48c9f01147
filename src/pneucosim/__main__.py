"""`python -m pneucosim ...` is the `pneucosim` command."""
import sys

from .cli import main

sys.exit(main())
