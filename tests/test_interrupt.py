"""Ctrl-C: exit 130 with one line, the partial trace and a manifest saying "interrupted" are kept.

Tried for real: a `pneucosim run` subprocess gets SIGINT after it has started stepping (it lands
wherever the process is, mostly inside an FMU's Python code), and in-process a KeyboardInterrupt
raised inside the FMU's do_step (real FMU) and inside a fake instance's do_step.
"""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from support.paths import SCENARIOS
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.fmi.instance import FMUInstance


def _staged_trace(out):
    """The trace.csv of the run being staged beside `out`, once it has a few rows."""
    for folder in out.parent.glob(f".{out.name}.*.partial"):
        path = folder / "trace.csv"
        if path.exists() and path.stat().st_size > 2000:
            return path
    return None


@pytest.mark.integration
@pytest.mark.parametrize("delay", [0.0, 0.7])
def test_sigint_during_run_exits_130_and_keeps_the_partial_trace(tmp_path, fmu_dir, delay):
    out = tmp_path / "long"
    env = {**os.environ, "PNEUCOSIM_FMU_DIR": str(fmu_dir)}
    proc = subprocess.Popen([sys.executable, "-m", "pneucosim.cli", "run", str(SCENARIOS / "quickstart.yaml"),
                             "--out", str(out), "--quiet", "--no-plot", "--fmu-dir", str(fmu_dir),
                             "--set", "master.stop_time=10000", "--set", "output.interval=1e-3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 120
    while _staged_trace(out) is None and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(delay)
    assert proc.poll() is None, proc.stderr.read()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr.count("\n") == 1 and stderr.startswith("pneucosim: interrupted"), stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and 0 < manifest["steps_done"] < manifest["steps_planned"]
    names, data = read_trace(out / "trace.csv")
    assert names[0] == "time" and len(data) > 10
    assert data[-1, 0] <= manifest["end_time"] + 1e-3 + 1e-9  # where the run stopped (h = 1 ms)
    assert not list(tmp_path.glob(".*.partial"))  # staged folder renamed into place


PROBE = """
import json, os, signal, sys, threading
from pneucosim.cli import main
from pneucosim.fmi import instance
failures, original = [], instance.FMUInstance._check
def check(self, function, status):
    if status > 1:
        failures.append(function)
    return original(self, function, status)
instance.FMUInstance._check = check
path, out, fmu_dir, delay = sys.argv[1:]
main(["validate", path, "--fmu-dir", fmu_dir, "--quiet"])  # loads the FMUs once: the delay is stepping time
threading.Timer(float(delay), os.kill, (os.getpid(), signal.SIGINT)).start()
code = main(["run", path, "--out", out, "--quiet", "--no-plot", "--fmu-dir", fmu_dir])
print(json.dumps({"code": code, "failures": failures}), flush=True)
sys.stderr.flush()
instance.remove_extracted()
os._exit(0)  # as cli.entry does after an interrupt: the final garbage collection may crash in FMU code
"""


@pytest.mark.integration
def test_sigint_in_process_lands_in_fmu_calls_and_gives_130(paper_raw, tmp_path, fmu_dir):
    """A real SIGINT to a process running `main` in-process on real FMUs, at several moments (one per
    process, as at a terminal). Most land inside an FMU's Python code (pythonfmu then logs only
    "unknown error" and returns fatal); every one must end as "interrupted", never as an FMU failure.
    Runs at least 3 processes and until one interrupt has landed inside an FMU call (at most 8)."""
    paper_raw["master"]["stop_time"] = 10000.0
    path = tmp_path / "s.json"
    path.write_text(json.dumps(paper_raw))
    landed = 0
    for n in range(8):
        out = tmp_path / f"o{n}"
        proc = subprocess.run([sys.executable, "-c", PROBE, str(path), str(out), str(fmu_dir), str(0.3 + 0.15 * n)],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        result = json.loads(proc.stdout.splitlines()[-1])
        assert result["code"] == 130 and proc.stderr == "pneucosim: interrupted\n", proc.stderr
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["status"] == "interrupted" and (out / "trace.csv").exists()
        landed += bool(result["failures"])
        if landed >= 1 and n >= 2:
            break
    assert landed >= 1, f"none of {n + 1} interrupts landed inside an FMU call"


def test_check_turns_a_failed_call_after_sigint_into_keyboard_interrupt():
    from collections import deque

    from pneucosim.errors import FMUError
    from pneucosim.fmi import instance
    inst = FMUInstance.__new__(FMUInstance)
    inst.name, inst.time, inst.log, inst._sigints = "plant", 1.0, deque(["unknown error"]), instance._SIGINTS[0]
    with pytest.raises(FMUError, match="unknown error"):
        inst._check("fmi2DoStep", 4)  # no SIGINT: an FMU failure
    inst.log.append("KeyboardInterrupt()")
    with pytest.raises(KeyboardInterrupt):
        inst._check("fmi2DoStep", 4)
    inst.log.clear()
    instance._SIGINTS[0] += 1  # as _note_sigint does
    with pytest.raises(KeyboardInterrupt):
        inst._check("fmi2SetReal", 4)
    inst.log.append("unknown error")
    with pytest.raises(FMUError):
        inst._check("fmi2SetReal", 4)  # counted once: a later failure is a failure again


def test_keyboard_interrupt_in_a_fake_instance(tmp_path, monkeypatch):
    """KeyboardInterrupt from a fake instance's do_step at t = 1.0: manifest "interrupted", files kept."""
    import functools

    from pneucosim.cosim import results
    from support.fakes import Fake, fake_plan

    class Interrupted(Fake):
        def do_step(self, t, h):
            if self.name == "b" and t >= 1.0:
                raise KeyboardInterrupt
            super().do_step(t, h)

    plan = fake_plan("gauss-seidel", ["a", "b"])
    monkeypatch.setattr(runner, "make_plan", lambda s, fmu_dir=None: plan)
    monkeypatch.setattr(runner, "Execution", functools.partial(runner.Execution, factory=Interrupted))
    monkeypatch.setattr(results, "file_hash", lambda path: "fake")
    with pytest.raises(KeyboardInterrupt):
        runner.run(plan.scenario, tmp_path, plot=True)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["status"] == "interrupted" and manifest["steps_done"] == 2 and manifest["error"]
    names, data = read_trace(tmp_path / "trace.csv")
    assert list(data[:, 0]) == [0.0, 0.5, 1.0] and not (tmp_path / "figure.png").exists()
