"""An FMU that asks to end the simulation (FMI 2.0: fmi2DoStep returns fmi2Discard, then
fmi2GetBooleanStatus(fmi2Terminated) succeeds with true) ends the run cleanly in both loops; any other
answer keeps the discard a failure. The FMU is tests/support/c_fmu/counter.c (tests/support/cfmu.py), whose outputs
after k steps of h are known by hand: x = k·h, counter = k.

FMI 3.0's way, terminateSimulation from fmi3DoStep, ends a run cleanly too, in both loops: the steps up
to the one that asked are recorded, every instance is terminated and freed, the run's status is
stopped and the manifest says who ended it and when (stopped_by). The FMU that asks is a SignalSource
built with tests/support/c_host/stopping_source.c."""
import copy
import csv
import json
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest

import pneucosim
from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import read_trace
from pneucosim.errors import FMUError
from pneucosim.builtin import native, standalone
from support.cfmu import build_counter, needs_cc
from support.paths import C_HOST

pytestmark = [pytest.mark.integration, needs_cc]

H, STOP_AT = 0.1, 0.9 - 1e-9  # the step starting at t_9 = 0.9 is refused: 9 steps complete


@pytest.fixture(scope="module")
def counter(tmp_path_factory):
    return build_counter(tmp_path_factory.mktemp("counter"))


def _raw(counter, mode=0, interval=2 * H, second=False):
    fmus = {"a": {"fmu": str(counter), "parameters": {"stop_at": STOP_AT, "mode": mode}}}
    raw = {"name": "counter", "master": {"algorithm": "gauss-seidel", "step": H, "stop_time": 2.0},
           "fmus": fmus, "metrics": None, "output": {"interval": interval}}
    if second:  # b steps first and then a asks to stop: b has already taken the step a refused
        fmus["b"] = {"fmu": str(counter), "parameters": {}}
        raw["master"]["order"] = ["b", "a"]
        raw["connections"] = [["b.x", "a.u"]]
        raw["output"]["variables"] = ["a.x", "b.x", "a.y"]
    else:
        raw["output"]["variables"] = ["a.x", "a.counter"]
    return raw


def _run(raw, folder, monkeypatch, loop):
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    result = runner.run(scenario.parse(raw), folder, plot=False)
    names, data = read_trace(folder / "trace.csv")
    return result, {n: data[:, i] for i, n in enumerate(names)}


@pytest.mark.parametrize("loop", ["python", "c"])
def test_the_run_ends_after_the_last_completed_step(counter, tmp_path, monkeypatch, loop):
    result, trace = _run(_raw(counter), tmp_path, monkeypatch, loop)
    assert result.manifest["loop"] == ("python" if loop == "python" else "compiled")
    k = np.arange(0, 10, 2).tolist() + [9]  # every 2nd step, and the last completed one (step 9)
    assert trace["time"] == pytest.approx(np.array(k) * H, abs=1e-12)
    assert trace["a.x"] == pytest.approx(np.array(k) * H, abs=1e-12)  # x = t after the step
    assert result.trace["a.counter"].tolist() == k  # the Integer output too, also in the last row
    assert result.stopped_by == {"instance": "a", "time": pytest.approx(0.9, abs=1e-12), "step": 9}
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["status"] == "stopped" and manifest["error"] is None and manifest["steps_done"] == 9
    assert manifest["stopped_by"]["instance"] == "a" and manifest["end_time"] == pytest.approx(0.9, abs=1e-12)
    assert result.metrics["steps"] == 9
    with open(tmp_path / "events.csv") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["target"] == "a" and row["value"] == "stop" and row["step"] == "9"
    assert float(row["applied_time"]) == pytest.approx(0.9, abs=1e-12)


def test_fmpys_own_master_ends_at_the_same_point(counter, tmp_path, monkeypatch):
    """fmpy.simulate_fmu handles the same rule (it then records the FMU at fmi2LastSuccessfulTime)."""
    theirs = fmpy.simulate_fmu(str(counter), stop_time=2.0, step_size=H, output_interval=H,
                               start_values={"stop_at": STOP_AT}, output=["x"])
    _, ours = _run(_raw(counter, interval=H), tmp_path, monkeypatch, "c")
    assert theirs["time"][-1] == pytest.approx(ours["time"][-1], abs=1e-12)
    steps = np.unique(np.round(theirs["time"] / H).astype(int))
    assert ours["time"] == pytest.approx(steps * H, abs=1e-12)
    assert ours["a.x"] == pytest.approx(theirs["x"][np.unique(np.round(theirs["time"] / H), return_index=True)[1]],
                                        abs=1e-12)


def test_a_second_instance_that_already_stepped_leaves_the_trace_at_the_last_completed_step(
        counter, tmp_path, monkeypatch):
    """b runs first and takes step 9, then a refuses it: the last row is still the point after step 8
    (t = 0.9), in both loops alike. a's last step (0.8 -> 0.9) saw b's x after b's same step, 0.9."""
    traces = [_run(_raw(counter, second=True), tmp_path / loop, monkeypatch, loop)[1] for loop in ("python", "c")]
    for trace in traces:
        assert trace["time"][-1] == pytest.approx(0.9, abs=1e-12)
        assert trace["b.x"][-1] == pytest.approx(0.9, abs=1e-12) and trace["a.x"][-1] == pytest.approx(0.9, abs=1e-12)
        assert trace["a.y"][-1] == pytest.approx(0.9, abs=1e-12)  # Gauss-Seidel: b's new x within the step
    assert all(np.array_equal(traces[0][n], traces[1][n]) for n in traces[0])


def test_the_command_exits_0_with_one_line(counter, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_raw(counter)))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "pneucosim: a asked to stop the simulation at t = 0.9 s\n" and captured.out == ""


@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("mode,why", [(1, "says false"), (2, "discards the inquiry"), (3, "fails the inquiry")])
def test_a_discard_without_a_request_to_stop_stays_a_failure(counter, tmp_path, monkeypatch, loop, mode, why):
    """The message is the FMU's own about the step, not the status inquiry's log line."""
    with pytest.raises(FMUError) as info:
        _run(_raw(counter, mode=mode), tmp_path, monkeypatch, loop)
    assert str(info.value) == "a: fmi2DoStep failed with status discard at t=0.9: the counter stops at t=0.9 (stop_at=0.9)"
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["status"] == "failed" and manifest["stopped_by"] is None and manifest["steps_done"] == 9


def test_the_command_fails_as_before_when_the_fmu_does_not_ask_to_stop(counter, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_raw(counter, mode=1)))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pneucosim: failed: a: fmi2DoStep failed with status discard")


@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("fail", [0, 1])
def test_a_pythonfmu_slave_asks_to_stop_by_returning_false_unless_it_logged_an_error(stopper, monkeypatch, loop, fail):
    """pythonfmu answers fmi2Terminated = true after any do_step that returned False; a step whose FMU
    logged an error (as pneucosim's own FMUs do when they fail) stays a failure."""
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    raw = {"name": "stopper", "master": {"algorithm": "gauss-seidel", "step": 0.5, "stop_time": 10.0}, "metrics": None,
           "fmus": {"s": {"fmu": str(stopper), "parameters": {"stop_at": 9.0, "fail": fail}}}}
    if fail:
        with pytest.raises(FMUError, match=r"^s: fmi2DoStep failed with status discard at t=9: the stopper failed$"):
            runner.run(scenario.parse(raw), None)
        return
    result = runner.run(scenario.parse(raw), None)
    assert result.stopped_by == {"instance": "s", "time": 9.0, "step": 18}
    assert result.trace["time"][-1] == 9.0 and len(result.trace) == 19


# An FMU that did the whole step before it asked to stop (complete = 1: fmi2LastSuccessfulTime = t + h,
# as the Reference FMU Stair): the master completes that step for every unit and ends after it, at
# t_10 = 1.0. By hand from counter.c: after step k - 1 (t_k = k·h) each instance has x = t_k and
# counter = k; b.y = the a.x that b saw at the start of its step: a's new x (t_k) when a steps first
# in Gauss-Seidel, else a's x from the step before (t_(k-1)); y = 0 at t0.
END, STEPS = 1.0, 10


def _pair(counter, algorithm="gauss-seidel", order=("a", "b"), interval=3 * H, a=None, b=None):
    fmus = {"a": {"fmu": str(counter), "parameters": {"stop_at": STOP_AT, "complete": 1, **(a or {})}},
            "b": {"fmu": str(counter), "parameters": b or {}}}
    return {"name": "pair", "master": {"algorithm": algorithm, "step": H, "stop_time": 2.0, "order": list(order)},
            "fmus": fmus, "connections": [["a.x", "b.u"]], "metrics": None,
            "output": {"interval": interval, "variables": ["a.x", "a.counter", "a.odd", "b.x", "b.y", "b.counter", "b.odd"]}}


def _expected(rows, algorithm, order):
    """The trace by hand at the steps `rows` (see above)."""
    k = np.array(rows)
    sees_new = algorithm == "gauss-seidel" and list(order) == ["a", "b"]
    y = np.where(k == 0, 0.0, (k if sees_new else k - 1) * H)
    return {"time": k * H, "a.x": k * H, "a.counter": k, "a.odd": k % 2, "b.x": k * H, "b.y": y, "b.counter": k,
            "b.odd": k % 2}


def _manifest(folder):
    manifest = json.loads((folder / "manifest.json").read_text())
    for key in ("started", "finished", "wall_time_s", "loop", "command"):
        manifest.pop(key)
    return manifest


@pytest.mark.parametrize("order", [("a", "b"), ("b", "a")])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_step_the_fmu_completed_before_it_asked_to_stop_is_completed_for_the_system(
        counter, tmp_path, monkeypatch, algorithm, order):
    """The run ends at t_10 = 1.0 with every output of that time in the last row (which the recorder
    writes as the last point: step 10 is not a multiple of the 3 steps between rows); a stepped first
    in the order leaves b's step to the master after a's discard. Both loops write the same files."""
    runs = {}
    for loop in ("python", "c"):
        result, trace = _run(_pair(counter, algorithm, order), tmp_path / loop, monkeypatch, loop)
        assert result.manifest["loop"] == ("python" if loop == "python" else "compiled")
        expected = _expected([0, 3, 6, 9, STEPS], algorithm, order)
        assert set(trace) == set(expected)
        for name, values in expected.items():
            assert trace[name] == pytest.approx(values, abs=1e-12), name
        assert result.trace["a.counter"].tolist() == expected["a.counter"].tolist()
        assert result.stopped_by == {"instance": "a", "time": pytest.approx(END, abs=1e-12), "step": STEPS}
        manifest = json.loads((tmp_path / loop / "manifest.json").read_text())
        assert manifest["status"] == "stopped" and manifest["error"] is None and manifest["steps_done"] == STEPS
        assert manifest["end_time"] == pytest.approx(END, abs=1e-12) and result.metrics["steps"] == STEPS
        with open(tmp_path / loop / "events.csv") as fh:
            (row,) = list(csv.DictReader(fh))
        assert row["target"] == "a" and row["value"] == "stop" and row["step"] == str(STEPS)
        assert float(row["applied_time"]) == pytest.approx(END, abs=1e-12)
        runs[loop] = (tmp_path / loop / "trace.csv").read_bytes(), _manifest(tmp_path / loop)
    assert runs["python"] == runs["c"]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_completed_step_may_be_the_grids_last_shorter_one(counter, tmp_path, monkeypatch, algorithm):
    """stop_time 0.95: step 9 is the last, 0.9 -> 0.95; the run ends at the stop time after it, and
    both loops (the compiled one runs that step alone) write the same files."""
    runs = {}
    for loop in ("python", "c"):
        raw = _pair(counter, algorithm)
        raw["master"]["stop_time"] = 0.95
        result, trace = _run(raw, tmp_path / loop, monkeypatch, loop)
        assert result.stopped_by == {"instance": "a", "time": 0.95, "step": STEPS}
        assert trace["time"][-1] == 0.95 and trace["a.x"][-1] == pytest.approx(0.95, abs=1e-12)
        assert trace["b.x"][-1] == pytest.approx(0.95, abs=1e-12) and trace["b.counter"][-1] == STEPS
        assert trace["b.y"][-1] == pytest.approx(0.95 if algorithm == "gauss-seidel" else 0.9, abs=1e-12)
        runs[loop] = (tmp_path / loop / "trace.csv").read_bytes(), _manifest(tmp_path / loop)
    assert runs["python"] == runs["c"]


@pytest.mark.parametrize("loop", ["python", "c"])
def test_fmpys_own_master_also_ends_after_the_completed_step(counter, tmp_path, monkeypatch, loop):
    """fmpy.simulate_fmu records its last sample at fmi2LastSuccessfulTime: 1.0 here, counter = 10."""
    theirs = fmpy.simulate_fmu(str(counter), stop_time=2.0, step_size=H, output_interval=H,
                               start_values={"stop_at": STOP_AT, "complete": 1}, output=["x", "counter"])
    raw = _raw(counter, interval=H)
    raw["fmus"]["a"]["parameters"]["complete"] = 1
    _, ours = _run(raw, tmp_path, monkeypatch, loop)
    assert theirs["time"][-1] == pytest.approx(END, abs=1e-12) and theirs["counter"][-1] == STEPS
    first = np.unique(np.round(theirs["time"] / H), return_index=True)[1]
    assert ours["time"] == pytest.approx(theirs["time"][first], abs=1e-12)
    assert ours["a.x"] == pytest.approx(theirs["x"][first], abs=1e-12)
    assert ours["a.counter"].tolist() == theirs["counter"][first].tolist() == list(range(STEPS + 1))


@pytest.mark.parametrize("loop", ["python", "c"])
def test_a_failing_last_successful_time_inquiry_means_the_step_was_not_completed(counter, tmp_path, monkeypatch, loop):
    """complete = 2: the FMU did the step but fmi2GetRealStatus fails: the run ends as before, after step
    8 at t = 0.9 (the FMU's x of 1.0 is never read), and the inquiry's log line is not the message."""
    raw = _raw(counter)
    raw["fmus"]["a"]["parameters"]["complete"] = 2
    result, trace = _run(raw, tmp_path, monkeypatch, loop)
    assert trace["time"][-1] == pytest.approx(0.9, abs=1e-12) and trace["a.x"][-1] == pytest.approx(0.9, abs=1e-12)
    assert result.stopped_by == {"instance": "a", "time": pytest.approx(0.9, abs=1e-12), "step": 9}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("b,end", [({"complete": 1}, STEPS), ({"complete": 0}, 9), ({"complete": 2}, 9)])
def test_a_later_unit_that_asks_to_stop_too_ends_the_run_after_the_last_step_all_completed(
        counter, tmp_path, monkeypatch, algorithm, b, end):
    """b, stepped after a by the master in the completion, asks to stop at the same step: the run ends
    after that step when b completed it as well, else after the step before; stopped_by names a, the
    first to ask, in both loops alike."""
    runs = {}
    for loop in ("python", "c"):
        result, trace = _run(_pair(counter, algorithm, b={"stop_at": STOP_AT, **b}), tmp_path / loop, monkeypatch, loop)
        assert result.stopped_by == {"instance": "a", "time": pytest.approx(end * H, abs=1e-12), "step": end}
        expected = _expected([0, 3, 6, 9] + ([STEPS] if end == STEPS else []), algorithm, ("a", "b"))
        for name, values in expected.items():
            assert trace[name] == pytest.approx(values, abs=1e-12), name
        runs[loop] = (tmp_path / loop / "trace.csv").read_bytes(), _manifest(tmp_path / loop)
    assert runs["python"] == runs["c"]


@pytest.mark.parametrize("loop", ["python", "c"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_later_unit_that_fails_in_the_completion_fails_the_run(counter, tmp_path, monkeypatch, loop, algorithm):
    with pytest.raises(FMUError) as info:
        _run(_pair(counter, algorithm, b={"stop_at": STOP_AT, "mode": 1}), tmp_path, monkeypatch, loop)
    assert str(info.value) == "b: fmi2DoStep failed with status discard at t=0.9: the counter stops at t=0.9 (stop_at=0.9)"
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["status"] == "failed" and manifest["stopped_by"] is None and manifest["steps_done"] == 9


def test_the_command_names_the_end_of_the_completed_step(counter, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_pair(counter)))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "pneucosim: a asked to stop the simulation at t = 1 s\n" and captured.out == ""


def test_a_step_ends_at_the_last_successful_time_within_the_guards_tolerance():
    from pneucosim.fmi.instance import reached
    assert reached(0.9 + 0.1, 0.9, 0.1) and reached(1.0, 0.9, 0.1) and reached(9.0, 8.8, 0.2)
    assert reached(1.0 + 1e-11, 0.9, 0.1) and not reached(1.0 + 1e-9, 0.9, 0.1)
    assert not reached(0.9, 0.9, 0.1) and not reached(float("nan"), 0.9, 0.1) and not reached(float("inf"), 0.9, 0.1)
    assert reached(1e6 + 1e6, 1e6, 1e6) and not reached(1e6 + 1e6 + 0.01, 1e6, 1e6)


@pytest.fixture(scope="module")
def stopping_source(native3_fmu_dir, tmp_path_factory):
    """SignalSource.fmu (FMI 3.0) whose binary asks to terminate once a step reaches t = 0.25."""
    folder = tmp_path_factory.mktemp("stopping")
    original = native3_fmu_dir / "SignalSource.fmu"
    zipfile.ZipFile(original).extractall(folder / "x")
    src = folder / "x" / "sources"
    files = [str(src / f) for f in native.c_files("SignalSource", 3) if f != "signal_source.c"]
    binary = folder / "SignalSource.so"
    subprocess.run(standalone.compiler() + ["-shared", "-fPIC", "-O2", "-ffp-contract=off", f"-I{src}",
                              "-DPC_STOP_AT=0.25", "-o", str(binary), *files, str(C_HOST / "stopping_source.c"),
                              "-lm"], check=True, capture_output=True)
    fmu = folder / "SignalSource.fmu"
    with zipfile.ZipFile(original) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.infolist():
            data = binary.read_bytes() if item.filename == "binaries/x86_64-linux/SignalSource.so" else zin.read(item)
            zout.writestr(item, data)
    return fmu


@pytest.mark.parametrize("loop", ["c", "python"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_terminate_simulation_ends_the_run_cleanly(stopping_source, native3_fmu_dir, paper_raw, monkeypatch,
                                                   loop, algorithm):
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    raw = paper_raw
    raw["master"].update(algorithm=algorithm, stop_time=1.0, fmi_version=3)
    raw["master"].pop("order")
    raw["signals"] = {}
    raw["metrics"] = None
    raw["fmus"]["source"] = {"fmu": str(stopping_source), "parameters": {"kind": 1, "amplitude": 1.0}}
    raw["connections"].append(["source.y", "controller.r"])
    result = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native3_fmu_dir)
    m = result.manifest
    assert m["status"] == "stopped" and m["loop"] == ("compiled" if loop == "c" else "python")
    assert m["stopped_by"] == {"instance": "source", "time": 0.25, "step": 250}
    assert m["steps_done"] == 250 and m["end_time"] == 0.25
    assert result.trace["time"][-1] == 0.25 and len(result.trace) == 251
    full = pneucosim.run(copy.deepcopy(raw) | {"fmus": {**raw["fmus"], "source": {
        "fmu": "SignalSource", "parameters": {"kind": 1, "amplitude": 1.0}}}}, plot=False, fmu_dir=native3_fmu_dir)
    assert full.trace[:251].tobytes() == result.trace.tobytes()  # the same steps up to the end
