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


def test_controller_equivalent_law_keeps_its_commands_and_estimate(slave_classes):
    """The class against smc.model_law called by hand with a buffer of floor(D) + 2 commands."""
    _, Controller = slave_classes
    c = Controller(instance_name="c")
    c.law, c.loop_delay = 3, 1.5
    c.exit_initialization_mode()
    params = smc.PAPER_CONTROLLER._replace(law=3, loop_delay=1.5)
    sent, S_prev, psi, ym, vm = [0.0, 0.0, 0.0], None, 0.0, 0.0, 0.0
    for k, (y, v) in enumerate([(0.1, 0.2), (0.12, 0.1), (0.13, -0.3), (0.11, 0.0), (0.1, 0.05)]):
        c.y, c.v, c.r = y, v, 1.0
        assert c.do_step(k * 1e-3, 1e-3)
        e, S, w = smc.measure(y, v, 1.0, ym, vm, params)
        u, psi = smc.model_law(S, w, 1e-3, params, S_prev, psi, sent)
        assert (c.u, c.S, c.w, c.e) == (u, S, w, e)
        sent, S_prev = sent[1:] + [u], S
        ym, vm = smc.reference_step(ym, vm, 1.0, smc.transition_matrix(64.0, 16.0, 1e-3), 64.0, 64.0)


def test_controller_rejects_bad_law_parameters(slave_classes):
    _, Controller = slave_classes
    c = Controller(instance_name="c")
    for name, value, message in [("M_nominal", 0.0, "M_nominal must be > 0, got 0.0"),
                                 ("estimator_gain", 1.5, "estimator_gain must be <= 1, got 1.5"),
                                 ("u_max", -1.0, "u_max must be >= 0 and finite (0: no bound beyond K), got -1.0"),
                                 ("loop_delay", -1.0, "loop_delay must be >= 0 and <= 1000 steps, got -1.0")]:
        c = Controller(instance_name="c")
        c.law = 3
        setattr(c, name, value)
        assert c.do_step(0.0, 1e-3) is False
        assert _last_log(c).msg == f"ValueError: {message}"


def test_plant_quantizes_its_measurement_and_its_command(slave_classes):
    Plant, _ = slave_classes
    p = Plant(instance_name="p")
    p.y0, p.v0, p.y_quantum, p.v_quantum, p.u_quantum = 0.5004, 1.0, 0.01, 0.25, 4.0
    p.exit_initialization_mode()
    assert (p.y, p.v) == (0.5, 1.0)
    p.u = 10.0  # applied as 8 (the nearest multiple of 4, half to even)
    p.do_step(0.2, 1e-3)
    y, v = cylinder.advance(0.2, 0.5004, 1.0, 8.0, 1e-3, 1e-4, cylinder.PAPER_CYLINDER)
    assert (p._y, p._v) == (y, v)
    assert p.y == 0.01 * round(y / 0.01) and p.v == 0.25 * round(v / 0.25)
    assert p.M == cylinder.mass(y, cylinder.PAPER_CYLINDER)  # from the state, not the measurement
