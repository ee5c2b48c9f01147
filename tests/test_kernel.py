"""The compiled loop (cosim/kernel.c, block mode) against the Python loop on the real FMUs.

The two loops make the same fmi2 calls with the same arguments in the same order, so every run
here must give the same trace to the bit, the same events, the same end (steps done, status, error
message) and the same metrics (the two sums, rms and tv_u, to rounding: the block mode sums
pairwise). The Python loop itself is checked against the in-process closed loop in test_master.py.
"""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim import toolchain as native
from pneucosim.cosim import blocks, kernel, runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.errors import PneucosimError

pytestmark = pytest.mark.integration

SUMMED = ("rms_error_after_transient", "tv_u_per_s")


def _run(raw, folder, monkeypatch, loop):
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    error = None
    try:
        runner.run(scenario.parse(raw), folder, plot=False)
    except PneucosimError as exc:
        error = str(exc)
    names, data = read_trace(folder / "trace.csv")
    manifest = json.loads((folder / "manifest.json").read_text())
    return {"error": error, "names": names, "data": data, "manifest": manifest,
            "metrics": json.loads((folder / "metrics.json").read_text()),
            "events": (folder / "events.csv").read_text()}


def _both(raw, tmp_path, monkeypatch):
    python = _run(raw, tmp_path / "python", monkeypatch, "python")
    compiled = _run(raw, tmp_path / "compiled", monkeypatch, "c")
    assert python["manifest"]["loop"] == "python" and compiled["manifest"]["loop"] == "compiled"
    assert compiled["names"] == python["names"]
    assert np.array_equal(compiled["data"], python["data"], equal_nan=True)
    assert compiled["events"] == python["events"]
    assert compiled["error"] == python["error"]
    for key in ("steps_done", "end_time", "status", "error"):
        assert compiled["manifest"][key] == python["manifest"][key], key
    assert compiled["metrics"].keys() == python["metrics"].keys()
    for key, value in python["metrics"].items():
        if key in SUMMED:
            assert compiled["metrics"][key] == pytest.approx(value, rel=1e-12, abs=1e-300), key
        elif key != "wall_time_s":
            assert compiled["metrics"][key] == value, key
    return python, compiled


def _set(raw, *items):
    for item in items:
        raw = scenario.apply_override(raw, item)
    return raw


@pytest.mark.parametrize("algorithm,order", [("gauss-seidel", ["controller", "plant"]),
                                             ("jacobi", ["plant", "controller"]),
                                             ("gauss-seidel", ["plant", "controller"])])
def test_small_blocks_events_envelope_and_a_short_last_step(paper_raw, tmp_path, monkeypatch, algorithm, order):
    """Blocks of 7 steps, events inside them, every 3rd step recorded with an envelope, and a stop
    time that ends in a shorter step: the blocks' seams must not show."""
    monkeypatch.setattr(blocks, "BLOCK_STEPS", 7)
    paper_raw["master"].update(algorithm=algorithm, order=order, stop_time=0.3005)
    paper_raw["output"].update(interval=3e-3, envelope=["controller.u", "plant.v"])
    paper_raw["metrics"]["transient"] = 0.1
    paper_raw["events"] = [{"time": 0.05, "set": {"plant.M0": 80.0}},
                           {"time": 0.1234, "set": {"controller.delta": 5.0}},
                           {"time": 9.0, "set": {"plant.M0": 10.0}}]  # after the stop: not applied
    python, compiled = _both(paper_raw, tmp_path, monkeypatch)
    assert compiled["manifest"]["steps_done"] == 301
    assert python["data"][-1, 0] == 0.3005
    assert "controller.u:max" in compiled["names"]


@pytest.mark.parametrize("signal", [
    {"type": "pulse", "low": -1.0, "high": 2.0, "period": 0.07, "width": 0.02, "start": 0.01},
    {"type": "table", "points": [[0, 0], [0.1, 1.5], [0.25, -0.5]], "interpolation": "linear"},
    {"type": "sine", "amplitude": 2.0, "omega": 31.0, "phase": 0.3, "offset": 0.1},
])
def test_dead_time_and_signals(paper_raw, tmp_path, monkeypatch, signal):
    paper_raw["master"].update(algorithm="jacobi", step=2.5e-4, stop_time=0.4)
    paper_raw["metrics"]["transient"] = 0.1
    paper_raw["fmus"]["plant"]["parameters"] = {"dead_time": 2.5 * 2.5e-4}
    paper_raw["signals"] = {"controller.r": signal}
    paper_raw["output"]["variables"].append("controller.r")
    _both(paper_raw, tmp_path, monkeypatch)


def test_a_failing_step_ends_both_loops_at_the_same_step(paper_raw, tmp_path, monkeypatch):
    """A negative max_step makes the plant's do_step fail at the event's step (k = 300)."""
    paper_raw["events"] = [{"time": 0.3, "set": {"plant.max_step": -1.0}}]
    python, compiled = _both(paper_raw, tmp_path, monkeypatch)
    assert "fmi2DoStep" in compiled["error"] and "max_step must be > 0" in compiled["error"]
    assert compiled["manifest"]["steps_done"] == 300 and compiled["manifest"]["status"] == "failed"
    assert compiled["data"][-1, 0] == pytest.approx(0.3)


def test_a_non_finite_command_is_divergence_at_its_step(paper_raw, tmp_path, monkeypatch):
    """Jacobi: after the event the controller's 1/q1 is inf and its u NaN; the plant still steps with
    the previous u, so it is the metrics (a watched value, alone in its block) that stop the run."""
    monkeypatch.setattr(blocks, "BLOCK_STEPS", 50)
    paper_raw["master"]["algorithm"] = "jacobi"
    paper_raw["events"] = [{"time": 0.2, "set": {"controller.q1": 1e-320}}]
    python, compiled = _both(paper_raw, tmp_path, monkeypatch)
    assert compiled["error"].startswith("diverged at t=0.201")
    assert compiled["manifest"]["steps_done"] == 200
    assert math.isclose(compiled["data"][-1, 0], 0.2)  # the trace holds every finite step


def test_runs_through_the_api_use_the_compiled_loop(paper_raw, monkeypatch):
    import pneucosim
    monkeypatch.delenv("PNEUCOSIM_KERNEL", raising=False)
    result = pneucosim.run(scenario.parse(paper_raw))
    assert result.manifest["loop"] == "compiled"


def test_without_a_compiler_runs_use_the_python_loop(paper_raw, tmp_path):
    """A fresh cache and CC=false: the kernel cannot be built, the run still works, the manifest says so;
    PNEUCOSIM_KERNEL=c is then one clear error, and a wrong value is named."""
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps(paper_raw))
    env = dict(os.environ, CC="false", PNEUCOSIM_CACHE=str(tmp_path / "cache"), PNEUCOSIM_KERNEL="auto")
    cli = [sys.executable, "-m", "pneucosim", "run", str(path)]
    done = subprocess.run(cli + ["--out", str(tmp_path / "out")], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "out" / "manifest.json").read_text())["loop"] == "python"
    assert "loop                             python (RuntimeError: false could not compile kernel.c" in done.stdout
    for value, message in (("c", "PNEUCOSIM_KERNEL=c: the compiled loop is not available"),
                           ("fast", "PNEUCOSIM_KERNEL: expected one of auto, c, python, got 'fast'")):
        failed = subprocess.run(cli + ["--out", str(tmp_path / value)], env=dict(env, PNEUCOSIM_KERNEL=value),
                                capture_output=True, text=True)
        assert failed.returncode != 0 and message in failed.stderr
        assert len(failed.stderr.strip().splitlines()) == 1, failed.stderr


def test_the_kernel_is_built_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PNEUCOSIM_CACHE", str(tmp_path))
    path = native.build(kernel.SOURCE)
    assert path.parent == tmp_path and path.exists()
    stamp = path.stat().st_mtime_ns
    assert native.build(kernel.SOURCE) == path and path.stat().st_mtime_ns == stamp
    monkeypatch.setenv("CC", "false")  # a second build would fail: the cached library is used
    assert native.build(kernel.SOURCE) == path
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".so") == [path.name]
