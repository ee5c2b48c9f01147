"""What the tests share besides fixtures (those are in tests/conftest.py): the paths and the paper
scenario (paths.py), the oracle loop (loops.py), the tiny C FMUs (cfmu.py, c_fmu/), the C physics as a
ctypes library (native_lib.py), the plain C FMI hosts (host.py, c_host/), a pythonfmu slave (py_fmu/),
the cases both SSP hosts run (ssp_hosts.py), the misuse fuzzers (misuse/) and the rig theory computed one
loop at a time (rig_reference.py, for tests/test_rig_speed.py and bench/rig_theory_speed.py). No test module imports
another test module: what two of them need is here."""
