"""Master-side signals against hand values, and their validation."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneucosim.config.scenario import Signal
from pneucosim.config.signals import make_block_signal, make_signal
from pneucosim.cosim import vector
from pneucosim.errors import ScenarioError


def test_paper_reference_is_sin_half_pi_t():
    f = make_signal({"type": "sine", "frequency": 0.25}, "s")
    g = make_signal({"type": "sine", "omega": 0.5 * math.pi}, "s")
    for t in (0.0, 0.3, 1.0, 7.77):
        assert f(t) == g(t) == math.sin(0.5 * math.pi * t)


def test_sine_offset_phase():
    f = make_signal({"type": "sine", "amplitude": 2, "omega": 3, "phase": 0.5, "offset": 1}, "s")
    assert f(0.7) == pytest.approx(1 + 2 * math.sin(2.1 + 0.5))


def test_step_pulse_table():
    step = make_signal({"type": "step", "time": 1.0, "before": 2, "after": 5}, "s")
    assert (step(0.999), step(1.0), step(9)) == (2, 5, 5)
    pulse = make_signal({"type": "pulse", "high": 50, "width": 3, "period": 6}, "s")
    assert [pulse(t) for t in (0, 2.99, 3, 5.99, 6, 9.5)] == [50, 50, 0, 0, 50, 0]
    hold = make_signal({"type": "table", "points": [[0, 0], [3, 50], [6, 0]]}, "s")
    assert [hold(t) for t in (-1, 0, 2.9, 3, 5, 7)] == [0, 0, 0, 50, 50, 0]
    lin = make_signal({"type": "table", "points": [[0, 0], [2, 10]], "interpolation": "linear"}, "s")
    assert [lin(t) for t in (-1, 0.5, 2, 3)] == [0, 2.5, 10, 10]


@pytest.mark.parametrize("spec,message", [
    ({"type": "sine"}, "exactly one of frequency"),
    ({"type": "sine", "frequency": 1, "omega": 2}, "exactly one of frequency"),
    ({"type": "sin", "frequency": 1}, "did you mean 'sine'"),
    ({"type": "step", "after": 1}, "s.time: required"),
    ({"type": "pulse", "period": 1, "width": 2}, "width: must be <= period"),
    ({"type": "pulse", "period": 0, "width": 0}, "period: must be > 0"),
    ({"type": "table", "points": [[0, 1], [0, 2]]}, "increase strictly"),
    ({"type": "constant", "value": 1, "amplitude": 2}, "s.amplitude: unknown key"),
    ({"type": "constant", "value": "1e-3x"}, "expected a number"),
])
def test_bad_signals_name_the_key(spec, message):
    with pytest.raises(ScenarioError, match=message):
        make_signal(spec, "s")


SPECS = [{"type": "sine", "amplitude": 2.5, "omega": 7.3, "phase": -0.4, "offset": 0.2},
         {"type": "sine", "frequency": 0.25},
         {"type": "constant", "value": 3},
         {"type": "step", "time": 0.5, "before": -1, "after": 2},
         {"type": "pulse", "low": 0, "high": 5, "period": 0.3, "width": 0.1, "start": 0.05},
         {"type": "table", "points": [[0, 1], [0.4, -2], [0.9, 3]], "interpolation": "linear"},
         {"type": "table", "points": [[0, 1], [0.4, -2]]}]


@settings(max_examples=40, deadline=None)
@given(start=st.floats(-1.0, 100.0), h=st.floats(1e-7, 1e-2), n=st.integers(1, 300))
def test_block_signals_equal_the_scalar_ones_to_the_bit(start, h, n):
    """The compiled loop's signals (a block of times at once) are the per-step values exactly."""
    ts = start + np.arange(n) * h
    for spec in SPECS:
        scalar, block = make_signal(dict(spec), "s"), make_block_signal(dict(spec), "s")
        got = block(ts)
        assert got.dtype == float and got.shape == (n,)
        assert got.tolist() == [float(scalar(t)) for t in ts.tolist()], spec
        compiled = vector.block_signal(Signal(("c", "r"), tuple(spec.items())))(ts)  # fmu_src/c's formula over the array (cosim/vector.c)
        assert compiled.tolist() == got.tolist(), spec
