"""The FMU classes instantiated directly, without building (as PythonFMU's own tests do)."""
import math

import pytest

from pneucosim.fmu_src import cylinder, smc


def test_controller_samples_at_the_start_of_the_step_and_latches(slave_classes):
    _, Controller = slave_classes
    c = Controller(instance_name="c")
    c.delta = 2.0
    c.exit_initialization_mode()
    assert (c.u, c.ym, c.S) == (0.0, 0.0, 0.0)  # null sample before the first step
    c.y, c.v, c.r = 0.1, 0.2, 1.0
    assert c.do_step(0.0, 1e-3)
    u, e, S, w = smc.control(0.1, 0.2, 1.0, 0.0, 0.0, smc.PAPER_CONTROLLER._replace(delta=2.0))
    assert (c.u, c.e, c.S, c.w, c.ym, c.vm) == (u, e, S, w, 0.0, 0.0)
    phi = smc.transition_matrix(64.0, 16.0, 1e-3)
    state = smc.reference_step(0.0, 0.0, 1.0, phi, 64.0, 64.0)
    c.do_step(1e-3, 1e-3)
    assert (c.ym, c.vm) == state  # the next sample sees the advanced reference model


def _last_log(slave):
    return slave._get_log_queue()[-1]


def test_controller_rejects_undefined_parameters_as_a_failed_step(slave_classes):
    _, Controller = slave_classes
    c = Controller(instance_name="c")
    c.delta = 0.0
    assert c.do_step(0.0, 1e-3) is False
    assert _last_log(c).msg == "ValueError: delta must be > 0, got 0.0" and _last_log(c).status.name == "error"
    c.delta, c.law = 1.0, 7
    assert c.do_step(0.0, 1e-3) is False and "law must be 0 (sat) or 1 (sign)" in _last_log(c).msg


def test_plant_integrates_with_held_input_and_reports_locals(slave_classes):
    Plant, _ = slave_classes
    p = Plant(instance_name="p")
    p.y0, p.v0 = 0.5, 1.0
    p.exit_initialization_mode()
    p.u = 10.0
    p.do_step(0.2, 1e-3)
    y, v = cylinder.advance(0.2, 0.5, 1.0, 10.0, 1e-3, 1e-4, cylinder.PAPER_CYLINDER)
    assert (p.y, p.v) == (y, v)
    assert p.M == cylinder.mass(y, cylinder.PAPER_CYLINDER)
    assert p.d == cylinder.disturbance(0.201, y, cylinder.PAPER_CYLINDER)


def test_plant_reports_divergence(slave_classes):
    Plant, _ = slave_classes
    p = Plant(instance_name="p")
    p.exit_initialization_mode()
    p.u = math.inf
    assert p.do_step(0.0, 1e-3) is False
    assert _last_log(p).msg.startswith("ArithmeticError: plant state diverged in the step from t=0")


def test_plant_with_dead_time_applies_the_input_of_one_step_earlier(slave_classes):
    Plant, _ = slave_classes
    p = Plant(instance_name="p")
    p.dead_time = 1e-3
    p.y0, p.v0 = 0.5, 1.0
    p.exit_initialization_mode()
    p.u = 10.0
    p.do_step(0.0, 1e-3)
    y, v = cylinder.advance(0.0, 0.5, 1.0, 0.0, 1e-3, 1e-4, cylinder.PAPER_CYLINDER)  # nothing arrived yet
    assert (p.y, p.v) == (y, v)
    p.u = -4.0
    p.do_step(1e-3, 1e-3)
    y, v = cylinder.advance(1e-3, y, v, 10.0, 1e-3, 1e-4, cylinder.PAPER_CYLINDER)
    assert (p.y, p.v) == pytest.approx((y, v), rel=0, abs=1e-12)
    assert len(p._history) <= 2  # the buffer keeps only what can still apply


def test_plant_rejects_a_negative_dead_time_as_a_failed_step(slave_classes):
    Plant, _ = slave_classes
    p = Plant(instance_name="p")
    p.dead_time = -1e-3
    p.exit_initialization_mode()
    assert p.do_step(0.0, 1e-3) is False
    assert _last_log(p).msg == "ValueError: dead_time must be >= 0 and finite, got -0.001"
