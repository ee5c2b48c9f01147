"""The rig's physics (fmu_src/rig.py) against independent computations: the static force per unit u,
the adiabatic law of closed chambers, the order of the RK4 integration, and eq. (3) as its limit of
ideal valves."""
import math

import pytest

from pneucosim.fmu_src import cylinder, rig

P = rig.BASELINE_RIG
D = rig.derived(P)
FRICTIONLESS = {"F_s": 1e-9, "F_c": 1e-9, "sigma0": 0.0, "sigma1": 0.0, "sigma2": 0.0}


def test_areas_and_rest_pressures_by_hand():
    A1, A2 = math.pi * 0.063 ** 2 / 4, math.pi * (0.063 ** 2 - 0.020 ** 2) / 4
    assert D.A1 == pytest.approx(A1, rel=1e-15) and D.A2 == pytest.approx(A2, rel=1e-15)
    assert P.F_s == pytest.approx(1e4 * A1) and P.F_s == pytest.approx(31.17, abs=0.01)
    assert rig.pneumatic_force(D.p1_rest, P.p2_rest, P, D) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("u", [-20000.0, -1.0, 0.0, 3.7, 1000.0, 50000.0])
def test_the_static_force_per_unit_u_is_kappa(u):
    """Pressures at their commands give F_p = κ·u while neither command reaches its limit."""
    pc1, pc2 = rig.commands(u, P, D)
    assert P.p_command_min < pc1 < P.p_command_max and P.p_command_min < pc2 < P.p_command_max
    assert rig.pneumatic_force(pc1, pc2, P, D) == pytest.approx(P.kappa * u, rel=1e-9, abs=1e-9)


def test_commands_clip_and_the_dac_rounds_to_its_levels():
    pc1, pc2 = rig.commands(1e9, P, D)
    assert (pc1, pc2) == (P.p_command_max, P.p_command_min)
    p12 = P._replace(dac_bits=12.0)
    q = (P.p_command_max - P.p_command_min) / 4095
    for u in (-3000.0, 123.0, 4567.0):
        for pc in rig.commands(u, p12, D):
            level = (pc - P.p_command_min) / q
            assert abs(level - round(level)) < 1e-6
        exact = rig.commands(u, P, D)
        assert all(abs(a - b) <= q / 2 + 1e-6 for a, b in zip(rig.commands(u, p12, D), exact))


def test_closed_chambers_keep_p_V_to_the_n():
    """No flow (C = 0) and no friction: the piston rides on two air springs, and p·V^n stays constant."""
    p = P._replace(C_valve=0.0, **FRICTIONLESS)
    d = rig.derived(p)
    state = (p.x0, 0.5, d.p1_rest, p.p2_rest, 0.0, 0.0, 0.0, 0.0, 0.0)  # set moving at 0.5 m/s

    def invariants(s):
        V1, V2 = p.V01 + d.A1 * s[0], p.V02 + d.A2 * (p.stroke - s[0])
        return s[2] * V1 ** p.n_poly, s[3] * V2 ** p.n_poly
    start = invariants(state)
    moved = 0.0
    for _ in range(200):
        state = rig.advance(state, 0.0, 1e-3, 1e-5, p)
        moved = max(moved, abs(state[0] - p.x0))
        for a, b in zip(invariants(state), start):
            assert a == pytest.approx(b, rel=1e-9)
    assert moved > 0.01  # the pressures really changed


def test_rk4_converges_at_fourth_order():
    """From a moving state with the valves open, halving max_step divides the error by about 16."""
    start = rig.advance(rig.rest_state(P, D), 2000.0, 0.05, 2e-5, P)
    h = 0.004
    ref = rig.advance(start, 2000.0, h, h / 1024, P)
    errors = [abs(rig.advance(start, 2000.0, h, h / n, P)[0] - ref[0]) for n in (8, 16, 32)]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.6 < q < 4.4 for q in orders), (errors, orders)


def test_ideal_valves_reduce_the_rig_to_eq_3():
    """With ever faster, larger valves and no friction the rig's y(t) under the same u(t) tends to that of
    eq. (3): ÿ = 13.59·u/M with y in mm (cylinder.advance with M1 = 0, no friction, no disturbance)."""
    plant = cylinder.PAPER_CYLINDER._replace(M1=0.0, friction_coulomb=0.0, friction_stribeck=0.0,
                                             disturbance_amplitude=0.0)
    h, steps = 1e-3, 150

    def u_of(k):
        return 4000.0 * math.sin(2 * math.pi * 4.0 * k * h)

    y3 = v3 = 0.0
    ideal = []
    for k in range(steps):
        y3, v3 = cylinder.advance(k * h, y3, v3, u_of(k), h, 1e-4, plant)
        ideal.append(y3)
    gaps = []
    for f_v in (30.0, 300.0, 2000.0):  # the conductance grows with f_v: the pressure loop keeps its damping
        p = P._replace(f_v=f_v, C_valve=1e-8 * f_v / 30.0, dp_band=15000.0, **FRICTIONLESS)
        state = rig.rest_state(p, rig.derived(p))
        gap = 0.0
        for k in range(steps):
            state = rig.advance(state, u_of(k), h, 1e-5, p)
            gap = max(gap, abs(rig.position_mm(state[0], 0.0, p) - ideal[k]))
        gaps.append(gap / max(map(abs, ideal)))
    assert gaps[0] > 3 * gaps[1] > 9 * gaps[2] and gaps[2] < 0.01, gaps


def test_end_stops_hold_the_piston_inside_its_travel():
    p = P._replace(**FRICTIONLESS)
    state = rig.rest_state(p, rig.derived(p))
    for _ in range(800):  # full force toward the rod end for 0.8 s (it arrives after about 0.45 s)
        state = rig.advance(state, 1e7, 1e-3, 2e-5, p)
        assert 0.0 <= state[0] <= p.stroke
    assert state[0] == p.stroke and state[1] == 0.0
    assert rig.end_stop((-1e-3, -0.2, *state[2:]), p)[:2] == (0.0, 0.0)
    assert rig.end_stop((-1e-3, 0.2, *state[2:]), p)[:2] == (0.0, 0.2)


@pytest.mark.parametrize("r, expected", [(0.0, 1.0), (0.3, 1.0), (0.65, math.sqrt(0.75)), (1.0, 0.0), (1.2, 0.0)])
def test_iso_6358_flow_function(r, expected):
    assert rig.flow_function(r, 0.3) == pytest.approx(expected, rel=1e-12)


def test_lugre_steady_state_is_the_stribeck_curve():
    """At constant velocity the bristles settle at z = g(v)·sign(v)/σ0, so F_f = g(v)·sign(v) + σ2·v."""
    for v in (-0.05, -0.004, 0.002, 0.01, 0.2):
        g = P.F_c + (P.F_s - P.F_c) * math.exp(-(v / P.v_s) ** 2)
        z = math.copysign(g, v) / P.sigma0
        dz, force = rig.lugre(v, z, P)
        assert dz == pytest.approx(0.0, abs=1e-12)
        assert force == pytest.approx(math.copysign(g, v) + P.sigma2 * v, rel=1e-12)
