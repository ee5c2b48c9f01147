"""The loop and its algorithms against small fake instances (no FMI): data flow and lifecycle."""
import pytest

from pneucosim.cosim.master import Execution
from support.fakes import Fake, fake_plan


def _run(algorithm, order, fail_at=None):
    Fake.calls = []
    made = {}

    def factory(name, info):
        made[name] = Fake(name, info, fail_at if name == "b" else None)
        return made[name]
    ex = Execution(fake_plan(algorithm, order), factory=factory)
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
