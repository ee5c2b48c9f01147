"""The recorder: decimation, envelope columns, and the default interval."""
import numpy as np
import pytest

from pneucosim.config import scenario
from pneucosim.cosim import runner
from pneucosim.cosim.recorder import decimation, read_trace
from pneucosim.errors import ScenarioError

pytestmark = pytest.mark.integration


def test_decimation():
    assert decimation(None, 1e-6) == 1000 and decimation(None, 1e-2) == 1
    assert decimation(1e-2, 1e-3) == 10 and decimation(1.04e-2, 1e-3) == 10


def _trace(raw, out, *overrides):
    for item in overrides:
        raw = scenario.apply_override(raw, item)
    runner.run(scenario.parse(raw), out, plot=False)
    names, data = read_trace(out / "trace.csv")
    return {n: data[:, i] for i, n in enumerate(names)}


def test_envelope_holds_the_extremes_of_every_step_between_rows(paper_raw, tmp_path):
    full = _trace(paper_raw, tmp_path / "full", "controller.law=sign", "master.stop_time=0.2", "metrics.transient=0.1")
    dec = _trace(paper_raw, tmp_path / "dec", "controller.law=sign", "master.stop_time=0.2", "metrics.transient=0.1",
                 "output.interval=1e-2", "output.envelope=[controller.u]")
    u = full["controller.u"]
    assert np.array_equal(dec["time"], full["time"][::10])
    assert np.array_equal(dec["controller.u"], u[::10])
    lo = [u[0]] + [u[i - 9:i + 1].min() for i in range(10, len(u), 10)]
    hi = [u[0]] + [u[i - 9:i + 1].max() for i in range(10, len(u), 10)]
    assert np.array_equal(dec["controller.u:min"], lo) and np.array_equal(dec["controller.u:max"], hi)
    assert np.all(dec["controller.u:max"][1:] - dec["controller.u:min"][1:] > 1e4)  # the sign law chatters


def test_envelope_must_be_recorded(paper_raw):
    from pneucosim.cosim import system
    s = scenario.parse(scenario.apply_override(paper_raw, "output.envelope=[plant.M]"))
    with pytest.raises(ScenarioError, match=r"output.envelope\[0\]: plant.M is not a recorded variable"):
        system.plan(s)
