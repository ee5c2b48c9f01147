"""Integer and Boolean outputs are recorded like Real ones, by default and by name, in trace.csv and
in the in-memory trace with int32 and bool fields, in both loops. The FMU is tests/support/c_fmu/counter.c
(tests/support/cfmu.py): after k steps of h its x is t0 + k·h, counter is k and odd is k % 2 == 1, so every
recorded value is known by hand."""
import json

import fmpy
import numpy as np
import pytest

from support.cfmu import build_counter, needs_cc
from pneucosim.cli import main
from pneucosim.config import scenario
from pneucosim.cosim import blocks, runner
from pneucosim.errors import ScenarioError

pytestmark = [pytest.mark.integration, needs_cc]


@pytest.fixture(scope="module")
def counter(tmp_path_factory):
    return build_counter(tmp_path_factory.mktemp("counter"))


def _raw(counter, **output):
    return {"name": "counter", "master": {"algorithm": "jacobi", "step": 0.25, "start_time": 1.0, "stop_time": 3.6},
            "fmus": {"a": {"fmu": str(counter)}, "b": {"fmu": str(counter)}},
            "connections": [["a.x", "b.u"]], "metrics": None, "output": output}


def _run(raw, folder, monkeypatch, loop):
    monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
    return runner.run(scenario.parse(raw), folder, plot=False)


def _steps(trace):
    """The step index of each row: t = 1 + k·0.25 (the last row, 3.6, after the shorter 11th step)."""
    return np.where(np.isclose(trace["time"], 3.6), 11, np.round((trace["time"] - 1.0) / 0.25)).astype(int)


@pytest.mark.parametrize("loop", ["python", "c"])
def test_every_output_is_recorded_by_default_with_its_type(counter, tmp_path, monkeypatch, loop):
    monkeypatch.setattr(blocks, "BLOCK_STEPS", 4)  # blocks end between the recorded rows
    result = _run(_raw(counter, interval=0.5), tmp_path, monkeypatch, loop)
    header = (tmp_path / "trace.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "a.x", "a.y", "a.counter", "a.odd", "b.x", "b.y", "b.counter", "b.odd"]
    for trace in (result.trace, runner.RunResult(None, {}, {}, [], result.recorder).trace):
        assert trace.dtype["a.counter"] == np.int32 and trace.dtype["b.odd"] == np.bool_
        assert trace.dtype["a.x"] == np.float64
        k = _steps(trace)
        assert k.tolist() == [0, 2, 4, 6, 8, 10, 11]
        assert trace["a.counter"].tolist() == k.tolist() and trace["b.counter"].tolist() == k.tolist()
        assert trace["a.odd"].tolist() == [bool(i % 2) for i in k]
        assert trace["a.x"] == pytest.approx(trace["time"], abs=1e-12)
        # Jacobi: b's u in step k is a.x at t_k, so b.y after step k is t_k = t_(k+1) - h (t0 before any)
        assert trace["b.y"][1:] == pytest.approx(1.0 + 0.25 * (k[1:] - 1), abs=1e-12)
    rows = (tmp_path / "trace.csv").read_text().splitlines()
    assert rows[2].split(",")[3:5] == ["2", "0"] and rows[-1].split(",")[3:5] == ["11", "1"]


def test_both_loops_write_the_same_trace(counter, tmp_path, monkeypatch):
    monkeypatch.setattr(blocks, "BLOCK_STEPS", 3)
    texts = []
    for loop in ("python", "c"):
        result = _run(_raw(counter, interval=0.25), tmp_path / loop, monkeypatch, loop)
        assert result.manifest["loop"] == ("python" if loop == "python" else "compiled")
        texts.append((tmp_path / loop / "trace.csv").read_text())
    assert texts[0] == texts[1]


def test_by_name_and_in_memory_as_fmpy_records_them(counter, monkeypatch):
    """fmpy.simulate_fmu of the same FMU gives the same values and the same dtypes."""
    result = pneucosim_run(_raw(counter, variables=["a.odd", "a.counter", "a.x"], interval=0.25), monkeypatch)
    theirs = fmpy.simulate_fmu(str(counter), start_time=1.0, stop_time=3.5, step_size=0.25, output_interval=0.25,
                               output=["odd", "counter", "x"])
    ours = result.trace[:len(theirs)]
    assert ours.dtype.names == ("time", "a.odd", "a.counter", "a.x")
    for name in ("odd", "counter", "x"):
        assert ours[f"a.{name}"].dtype == theirs[name].dtype
        assert np.array_equal(ours[f"a.{name}"], theirs[name])


def pneucosim_run(raw, monkeypatch):
    import pneucosim
    monkeypatch.delenv("PNEUCOSIM_KERNEL", raising=False)
    return pneucosim.run(raw)


def test_connections_stay_real_and_the_envelope_too(counter):
    raw = _raw(counter)
    raw["connections"] = [["a.counter", "b.u"]]
    with pytest.raises(ScenarioError, match=r"connections\[0\]\[0\]: a.counter is not Real"):
        scenario_plan(raw)
    raw = _raw(counter, variables=["a.counter"], envelope=["a.counter"])
    with pytest.raises(ScenarioError, match="output.envelope.0.: a.counter is not Real"):
        scenario_plan(raw)


def scenario_plan(raw):
    from pneucosim.cosim import system
    return system.plan(scenario.parse(raw))


def test_the_command_records_them(counter, tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_raw(counter, variables=["b.counter"])))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-plot"]) == 0
    lines = (tmp_path / "o" / "trace.csv").read_text().splitlines()
    assert lines[0] == "time,b.counter" and [row.split(",")[1] for row in lines[1:]] == [str(k) for k in range(12)]


@pytest.mark.parametrize("loop", ["python", "c"])
def test_fmi3_int32_and_boolean_outputs(tmp_path, monkeypatch, loop):
    """An FMI 3.0 FMU's Int32 and Boolean outputs (tests/support/c_fmu/counter3.c): fmi3GetInt32 and fmi3GetBoolean,
    whose values are one byte each (two Booleans side by side), as fmpy records them; before, the master
    called fmi2GetInteger on the FMI 3.0 binary and the run ended in a traceback (the Reference FMU Stair)."""
    from support.cfmu import build_counter3
    fmu = build_counter3(tmp_path / "fmu")
    monkeypatch.setattr(blocks, "BLOCK_STEPS", 3)
    raw = {"name": "counter3", "master": {"step": 0.25, "stop_time": 2.5}, "fmus": {"a": {"fmu": str(fmu)}},
           "metrics": None, "output": {"interval": 0.25}}
    result = _run(raw, tmp_path / "o", monkeypatch, loop)
    assert result.manifest["status"] == "ok" and result.manifest["fmus"]["a"]["fmi_version"] == "3.0"
    rows = (tmp_path / "o" / "trace.csv").read_text().splitlines()
    assert rows[0] == "time,a.x,a.counter,a.odd,a.even"
    assert [r.split(",")[2:] for r in rows[1:]] == [[str(k), str(k % 2), str(1 - k % 2)] for k in range(11)]
    theirs = fmpy.simulate_fmu(str(fmu), stop_time=2.5, step_size=0.25, output_interval=0.25)
    for name in ("x", "counter", "odd", "even"):
        assert result.trace[f"a.{name}"].dtype == theirs[name].dtype
        assert np.array_equal(result.trace[f"a.{name}"], theirs[name])
