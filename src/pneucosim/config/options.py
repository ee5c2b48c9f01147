"""Command-line option values: argparse with one-line errors, and the checked types of --interval and
--workers (the CLI's other values, --set and --steps, are parsed by overrides.py and analysis.studies.study)."""
from __future__ import annotations

import argparse
import math
import re

# a value that starts like a negative number ('-1e-4', '-.5', '-1e-4:1e-3:3') is a value, not an option:
# argparse's own pattern misses the exponent forms, so '--steps -1e-4' said 'expected one argument'
NEGATIVE_NUMBER = re.compile(r"^-\.?\d")


class Parser(argparse.ArgumentParser):
    """argparse with its errors on one line ('pneucosim: error: ...'), exit 2, without the usage block;
    negative numbers in every notation are values (NEGATIVE_NUMBER), so their own checks word the error."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message):
        message = " ".join(message.split())
        message = line(message)
        self.exit(2, f"pneucosim: error: {message} (see pneucosim {self.prog.split()[-1]} --help)\n"
                  if " " in self.prog else f"pneucosim: error: {message} (see pneucosim --help)\n")


def line(text) -> str:
    """One printable line: line breaks and other control characters in user values shown escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in " ".join(str(text).split("\n")))


def option(convert, ok, allowed):
    """An argparse type: convert(text), refused on one line unless ok(value)."""
    def check(text):
        try:
            value = convert(text)
        except (ValueError, OverflowError):
            value = None
        if value is None or not ok(value):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value
    return check


interval = option(float, lambda x: math.isfinite(x) and x > 0, "a finite number > 0")
workers = option(int, lambda n: n >= 1, ">= 1 (an integer)")
