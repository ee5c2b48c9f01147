"""The misuse fuzzers (tests/test_misuse.py): random call sequences through ctypes into one FMU binary,
each call checked against an independent model of the FMI rules, in child processes (a crash kills a
child, not the test run). FMI 2.0: fmi2.py draws the sequences (calls.py, states.py) and checks them
against oracle.py, run.py runs them in children and collects a Report, wine.py makes the same calls
into the win64 loader under wine. FMI 3.0: fmi3.py, the child and its rules in one module. The
children run as `python -m support.misuse.fmi2` / `support.misuse.fmi3` with tests/ on the path."""
