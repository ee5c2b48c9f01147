"""No host dies when it exits after running our FMUs: pythonfmu 0.7.0's binary releases its
interpreter state twice at process exit (builtin/loader/linux64.c says how), and the heap of a host that
had run a pythonfmu FMU was corrupted then. CI saw it once as "corrupted double-linked list" and exit
134 after every test had passed.

The fault is made certain with a free() that never frees but overwrites what it is given
(tests/support/c_host/poison_free.c, LD_PRELOAD): a second release of the freed block is then a SIGSEGV at
exit instead of a corruption that may or may not abort. Each case runs in a child process that
prints "done" after the run and must then exit with 0:
- pneucosim's pythonfmu FMUs in fmpy (their loader calls pythonfmu's finalizePythonInterpreter from an
  exit handler of its own) and in the plain C host under env -i, where pythonfmu starts the
  interpreter itself;
- a plain pythonfmu FMU (no loader of ours) in pneucosim (fmi/pythonfmu_exit.py calls the binary's
  finalizePythonInterpreter at exit).
The control: the same plain pythonfmu FMU in bare fmpy still dies, so the poison does find the fault.
"""
import os
import subprocess
import sys

import pytest

from support.paths import C_HOST
from support.host import CC, coupled_args

pytestmark = [pytest.mark.integration, pytest.mark.skipif(CC is None or not sys.platform.startswith("linux"),
                                                          reason="needs a C compiler and glibc")]
SEGV = -11

FMPY_RUN = """
import sys
from fmpy import simulate_fmu
simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.01)
print("done")
"""
PNEUCOSIM_RUN = """
import sys
from pneucosim.config import scenario
from pneucosim.cosim.runner import run
raw = {"name": "stopper", "master": {"algorithm": "gauss-seidel", "step": 0.5, "stop_time": 10.0},
       "metrics": None, "fmus": {"s": {"fmu": sys.argv[1], "parameters": {"stop_at": 2.0}}}}
print(run(scenario.parse(raw), sys.argv[2]).manifest["status"])
print("done")
"""


@pytest.fixture(scope="module")
def poison(tmp_path_factory):
    out = tmp_path_factory.mktemp("poison") / "poison_free.so"
    proc = subprocess.run([CC, "-shared", "-fPIC", "-O2", "-o", str(out), str(C_HOST / "poison_free.c")],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def python_child(poison, code, *args):
    env = dict(os.environ, LD_PRELOAD=str(poison))
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env, capture_output=True, text=True,
                          timeout=300)


def test_our_pythonfmu_fmus_leave_fmpy_alive_at_exit(poison, fmu_dir):
    for name in ("PneumaticCylinder", "SlidingModeController"):
        proc = python_child(poison, FMPY_RUN, fmu_dir / f"{name}.fmu")
        assert proc.stdout.split()[-1:] == ["done"], proc.stderr
        assert proc.returncode == 0, f"{name}: fmpy exited with {proc.returncode} after the run\n{proc.stderr[-2000:]}"


def test_our_pythonfmu_fmus_leave_a_c_host_alive_at_exit(poison, host, unzipped):
    proc = subprocess.run([str(host), "coupled", *map(str, coupled_args(unzipped))],
                          env={"LD_PRELOAD": str(poison)}, capture_output=True, text=True, timeout=300)
    assert proc.stdout.count("\n") > 100, proc.stderr  # the loop ran (a row per step)
    assert proc.returncode == 0, f"the C host exited with {proc.returncode}\n{proc.stderr[-2000:]}"


def test_a_plain_pythonfmu_fmu_leaves_pneucosim_alive_at_exit(poison, stopper, tmp_path):
    """stopper: support/py_fmu/stopper.py built by pythonfmu alone, its binary pythonfmu's, with no loader."""
    proc = python_child(poison, PNEUCOSIM_RUN, stopper, tmp_path / "run")
    assert proc.stdout.split()[-2:] == ["stopped", "done"], proc.stderr
    assert proc.returncode == 0, f"pneucosim exited with {proc.returncode} after the run\n{proc.stderr[-2000:]}"


def test_control_the_same_plain_fmu_kills_bare_fmpy_at_exit(poison, stopper):
    """Without the cure the fault is there and the poison finds it (if pythonfmu stops releasing its
    state twice, this fails: then the two cures can go)."""
    proc = python_child(poison, FMPY_RUN, stopper)
    assert proc.stdout.split()[-1:] == ["done"], proc.stderr
    assert proc.returncode == SEGV, f"bare fmpy exited with {proc.returncode}, not SIGSEGV"
