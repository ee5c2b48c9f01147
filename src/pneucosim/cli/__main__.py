"""`python -m pneucosim.cli ...` is the `pneucosim` command."""
from . import entry

if __name__ == "__main__":
    entry()
