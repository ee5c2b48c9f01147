"""The loop and its algorithms against small fake instances (no FMI): data flow and lifecycle."""
from pathlib import Path

import pytest

from pneucosim.config import scenario
from pneucosim.cosim.master import Execution
from pneucosim.fmi.model import ModelInfo, Variable
from pneucosim.fmi.system import Plan


class Fake:
    """An instance whose output x is the number of steps taken plus 100·(last input seen)."""

    calls = []

    def __init__(self, name, info, fail_at=None):
        self.name, self.info, self.fail_at = name, info, fail_at
        self.values = {"x": 0.0, "inp": 0.0}
        self.steps, self.seen = 0, []

    def instantiate(self): Fake.calls.append((self.name, "instantiate"))
    def set(self, name, value): self.values[name] = value
    def initialize(self, t0, stop): Fake.calls.append((self.name, "initialize"))
    def real_port(self, names): return (list(names), [0.0] * len(names))
    def set_reals(self, port): self.values.update(zip(*port))
    def get_reals(self, port): port[1][:] = [self.values[n] for n in port[0]]
    def terminate(self): Fake.calls.append((self.name, "terminate"))
    def free(self): Fake.calls.append((self.name, "free"))

    def do_step(self, t, h):
        if self.fail_at is not None and t >= self.fail_at:
            raise RuntimeError(f"{self.name} failed at {t}")
        self.seen.append((t, self.values["inp"]))
        self.steps += 1
        self.values["x"] = self.steps + 100 * self.values["inp"]


INFO = ModelInfo(Path("fake.fmu"), "Fake", "Fake", "{0}", {
    "x": Variable("x", 0, "Real", "output", "continuous", "", None, None),
    "inp": Variable("inp", 1, "Real", "input", "continuous", "", None, None)})


def _plan(algorithm, order):
    raw = {"master": {"algorithm": algorithm, "order": order, "step": 0.5, "stop_time": 1.5},
           "fmus": {"a": {"fmu": "x"}, "b": {"fmu": "x"}},
           "connections": [["a.x", "b.inp"], ["b.x", "a.inp"]], "metrics": None}
    s = scenario.parse(raw)
    return Plan(s, {"a": INFO, "b": INFO}, {"a": [], "b": []}, tuple(order), ())


def _run(algorithm, order, fail_at=None):
    Fake.calls = []
    made = {}

    def factory(name, info):
        made[name] = Fake(name, info, fail_at if name == "b" else None)
        return made[name]
    ex = Execution(_plan(algorithm, order), factory=factory)
    return ex, made


def test_gauss_seidel_passes_new_outputs_within_the_step():
    ex, made = _run("gauss-seidel", ["a", "b"])
    ex.run()
    # a steps first on b's previous output; b then sees a's output of the same step
    assert made["a"].seen == [(0.0, 0.0), (0.5, 101.0), (1.0, 1010202.0)]
    assert made["b"].seen == [(0.0, 1.0), (0.5, 10102.0), (1.0, 101020203.0)]


def test_jacobi_passes_the_outputs_from_before_the_step():
    ex, made = _run("jacobi", ["a", "b"])
    ex.run()
    assert made["a"].seen == [(0.0, 0.0), (0.5, 1.0), (1.0, 102.0)]
    assert made["b"].seen == [(0.0, 0.0), (0.5, 1.0), (1.0, 102.0)]


def test_every_instance_is_freed_after_a_failure_and_none_is_terminated():
    ex, made = _run("gauss-seidel", ["a", "b"], fail_at=0.5)
    with pytest.raises(RuntimeError, match="b failed at 0.5"):
        ex.run()
    assert ("a", "free") in Fake.calls and ("b", "free") in Fake.calls
    assert not any(call == "terminate" for _, call in Fake.calls)
    assert ex.k == 1


def test_lifecycle_order_on_success():
    ex, _ = _run("jacobi", ["b", "a"])
    ex.run()
    kinds = [c for _, c in Fake.calls]
    assert kinds == ["instantiate", "instantiate", "initialize", "initialize",
                     "terminate", "terminate", "free", "free"]
