"""The coupling schedule (cosim/schedule.py) is what docs/timing.md says, and every loop makes its calls:
the Python loop, the completion of a step in which an FMU asked to stop, and the compiled loop."""
import copy
import re
from pathlib import Path

import numpy as np
import pytest

import pneucosim
from pneucosim.config import scenario
from pneucosim.cosim import schedule
from pneucosim.cosim.master import Execution
from pneucosim.cosim.schedule import DO_STEP, READ_OUTPUTS, SET_INPUTS
from pneucosim.errors import StopRequested
from pneucosim.fmi.model import ModelInfo, Variable
from pneucosim.cosim.system import Plan

DOCS = Path(__file__).resolve().parent.parent / "docs"

# Written out by hand from the definition of the two couplings (docs/timing.md, cosim/master.py).
EXPECTED = {
    ("gauss-seidel", ("a", "b")): [("set", "a"), ("step", "a"), ("read", "a"),
                                   ("set", "b"), ("step", "b"), ("read", "b")],
    ("jacobi", ("a", "b")): [("set", "a"), ("set", "b"), ("step", "a"), ("step", "b"),
                             ("read", "a"), ("read", "b")],
    ("gauss-seidel", ("a", "b", "c")): [("set", "a"), ("step", "a"), ("read", "a"),
                                        ("set", "b"), ("step", "b"), ("read", "b"),
                                        ("set", "c"), ("step", "c"), ("read", "c")],
    ("jacobi", ("a", "b", "c")): [("set", "a"), ("set", "b"), ("set", "c"),
                                  ("step", "a"), ("step", "b"), ("step", "c"),
                                  ("read", "a"), ("read", "b"), ("read", "c")],
}
CODES = {"set": SET_INPUTS, "step": DO_STEP, "read": READ_OUTPUTS}
RING = {2: [(("a", "x"), ("b", "inp")), (("b", "x"), ("a", "inp"))],
        3: [(("a", "x"), ("b", "inp")), (("b", "x"), ("c", "inp")), (("c", "x"), ("a", "inp"))]}


@pytest.mark.parametrize("algorithm,order", list(EXPECTED))
def test_the_schedule_of_each_coupling(algorithm, order):
    ops = schedule.schedule(algorithm, order, RING[len(order)])
    assert [(op.code, order[op.unit]) for op in ops] == [(CODES[c], name) for c, name in EXPECTED[algorithm, order]]
    for op in ops:  # a set carries the links into its unit, in connection order; the others none
        wanted = [(src, dst) for src, dst in RING[len(order)] if dst[0] == order[op.unit]] if op.code == SET_INPUTS else []
        assert list(op.links) == wanted


def test_docs_timing_lists_the_same_schedules():
    text = (DOCS / "timing.md").read_text(encoding="utf-8")
    lines = re.findall(r"^(gauss-seidel|jacobi) \[([a-z, ]+)\] +(.+)$", text, re.MULTILINE)
    assert len(lines) == len(EXPECTED)
    for algorithm, names, calls in lines:
        order = tuple(names.split(", "))
        assert calls == ", ".join(f"{c} {n}" for c, n in EXPECTED[algorithm, order])
        assert calls == schedule.describe(schedule.schedule(algorithm, order), order)


def _source_step(ops, order):
    """For each connection: does its input get the source's output of this step or of the step before?"""
    seen, out = set(), {}
    for op in ops:
        if op.code == READ_OUTPUTS:
            seen.add(order[op.unit])
        for src, dst in op.links:
            out[src, dst] = "this step" if src[0] in seen else "the step before"
    return out


@pytest.mark.parametrize("algorithm,order,command,feedback", [
    ("gauss-seidel", ("controller", "plant"), "this step", "the step before"),
    ("jacobi", ("controller", "plant"), "the step before", "the step before"),
    ("jacobi", ("plant", "controller"), "the step before", "the step before"),
    ("gauss-seidel", ("plant", "controller"), "the step before", "this step"),
])
def test_the_sources_behind_the_timing_table(algorithm, order, command, feedback):
    """docs/timing.md's table: the plant applies the controller's u of this step only in controller-first
    Gauss-Seidel (no delay: the plant's outputs of the step before are its state at t_k); Jacobi gives
    both the outputs of the step before (one step of delay)."""
    u, y = (("controller", "u"), ("plant", "u")), (("plant", "y"), ("controller", "y"))
    sources = _source_step(schedule.schedule(algorithm, order, [y, u]), order)
    assert sources == {u: command, y: feedback}


def test_an_unknown_algorithm_is_refused():
    with pytest.raises(ValueError, match="gauss-seidel, jacobi"):
        schedule.schedule("newton", ("a",))


class Logged:
    """A fake instance (no FMI) that logs its calls: output x = steps taken + 100 · (last input); asks
    to stop in its do_step from stop_at on, having completed the step."""

    log = []

    def __init__(self, name, info, stop_at=None):
        self.name, self.stop_at = name, stop_at
        self.values = {"x": 0.0, "inp": 0.0}
        self.steps = 0

    def instantiate(self): pass
    def set(self, name, value): self.values[name] = value
    def initialize(self, t0, stop): pass
    def real_port(self, names): return (list(names), [0.0] * len(names))
    def terminate(self): pass
    def free(self): pass

    def set_reals(self, port):
        Logged.log.append(("set", self.name))
        self.values.update(zip(*port))

    def get_reals(self, port):
        Logged.log.append(("read", self.name))
        port[1][:] = [self.values[n] for n in port[0]]

    def do_step(self, t, h):
        Logged.log.append(("step", self.name))
        self.steps += 1
        self.values["x"] = self.steps + 100 * self.values["inp"]
        if self.stop_at is not None and t >= self.stop_at:
            raise StopRequested(self.name, t, completed=True)


INFO = ModelInfo(Path("fake.fmu"), "Fake", "Fake", "{0}", {
    "x": Variable("x", 0, "Real", "output", "continuous", "", None, None),
    "inp": Variable("inp", 1, "Real", "input", "continuous", "", None, None)})


def _execution(algorithm, order, stop_at=None):
    names = sorted(order)
    ring = RING[len(order)]
    raw = {"master": {"algorithm": algorithm, "order": list(order), "step": 0.5, "stop_time": 1.5},
           "fmus": {n: {"fmu": "x"} for n in names},
           "connections": [[".".join(src), ".".join(dst)] for src, dst in ring], "metrics": None}
    plan = Plan(scenario.parse(raw), dict.fromkeys(names, INFO), {n: [] for n in names}, tuple(order), ())
    Logged.log = []
    stops = stop_at or {}
    return Execution(plan, factory=lambda name, info: Logged(name, info, stops.get(name)))


@pytest.mark.parametrize("algorithm,order", [(a, o) for a, o in EXPECTED if len(o) == 3]
                         + [("gauss-seidel", ("c", "a", "b"))])
def test_the_python_loop_makes_the_schedules_calls(algorithm, order):
    ex = _execution(algorithm, order).run()
    one = [(schedule.NAMES[op.code], order[op.unit]) for op in ex.schedule]
    reads = [("read", n) for n in sorted(order)]  # the initial exchange reads every output once, in fmus order
    assert Logged.log == reads + one * 3
    assert ex.loop == "python" and ex.k == 3 and ex.stopped is None


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_completed_stop_finishes_the_step_with_the_rest_of_the_schedule(algorithm):
    """b asks to stop in step 1 (t = 0.5) after doing it: the step ends with the calls of the schedule
    after b's step, the run after step 1."""
    order = ("a", "b", "c")
    ex = _execution(algorithm, order, stop_at={"b": 0.5}).run()
    one = [(schedule.NAMES[op.code], order[op.unit]) for op in ex.schedule]
    reads = [("read", n) for n in sorted(order)]
    assert Logged.log == reads + one * 2
    assert ex.stopped == {"instance": "b", "time": 1.0, "step": 2} and ex.k == 2


def test_execution_keeps_its_stop_state():
    """A stop that did not complete the step ends the run after the step before, through the Execution."""
    ex = _execution("jacobi", ("a", "b"))
    ex.at_step(4)
    ex.stop_requested(StopRequested("a", 2.0, completed=False), show=pytest.fail)
    assert ex.k == 4 and ex.stopped == {"instance": "a", "time": ex.grid.time(4), "step": 4}


def _bits(trace):
    return {name: trace[name].view(np.uint64).tolist() for name in trace.dtype.names}


@pytest.mark.integration
@pytest.mark.parametrize("algorithm,order", [("gauss-seidel", ["source", "controller", "plant"]),
                                             ("gauss-seidel", ["plant", "source", "controller"]),
                                             ("jacobi", ["controller", "plant", "source"])])
def test_the_python_and_the_compiled_loop_give_the_same_bits_for_three_units(
        native_fmu_dir, paper_raw, monkeypatch, algorithm, order):
    raw = paper_raw
    raw["master"].update(algorithm=algorithm, order=order, stop_time=0.6)
    raw["signals"] = {}
    raw["fmus"]["source"] = {"fmu": "SignalSource", "parameters": {"kind": "sine", "amplitude": 1.0, "omega": 12.0}}
    raw["connections"].append(["source.y", "controller.r"])
    raw["output"]["variables"].append("source.y")
    runs = {}
    for loop in ("python", "c"):
        monkeypatch.setenv("PNEUCOSIM_KERNEL", loop)
        runs[loop] = pneucosim.run(copy.deepcopy(raw), plot=False, fmu_dir=native_fmu_dir)
    assert runs["python"].manifest["loop"] == "python" and runs["c"].manifest["loop"] == "compiled"
    assert np.unique(runs["c"].trace["source.y"]).size > 1
    assert _bits(runs["c"].trace) == _bits(runs["python"].trace)
