"""Small fake instances (no FMI) for tests of the loop and its algorithms (tests/test_master_fakes.py,
tests/test_interrupt.py)."""
from pathlib import Path

from pneucosim.config import scenario
from pneucosim.fmi.model import ModelInfo, Variable
from pneucosim.cosim.system import Plan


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


def fake_plan(algorithm, order):
    """The plan of two fakes a and b, each one's x into the other's inp, 3 steps of 0.5."""
    raw = {"master": {"algorithm": algorithm, "order": order, "step": 0.5, "stop_time": 1.5},
           "fmus": {"a": {"fmu": "x"}, "b": {"fmu": "x"}},
           "connections": [["a.x", "b.inp"], ["b.x", "a.inp"]], "metrics": None}
    s = scenario.parse(raw)
    return Plan(s, {"a": INFO, "b": INFO}, {"a": [], "b": []}, tuple(order), ())
