"""Hosting FMUs, any FMU: their model descriptions (model.py) and their instances, FMI 2.0 and 3.0 behind
one protocol (protocol.py, instance.py, instance3.py; fmpy's private API in fmpy_adapter.py alone)."""
