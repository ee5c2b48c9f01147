"""Producing the built-in FMUs (PneumaticCylinder, PneumaticRig, SlidingModeController, SignalSource):
kinds.py (which FMU a model name becomes, where it is built, the one build_all), build.py (pythonfmu),
native.py (C, FMI 2.0 and 3.0) with ctable.py and description3.py (the generated C table and FMI 3.0
description), documentation.py (documentation/index.html), standalone.py and loader/ (the binaries
that let a pythonfmu FMU run in non-Python hosts), stamps.py (the build records)."""
