"""The native FMUs' C physics (fmu_src/c) equals the Python functions of fmu_src/ bit for bit, function
by function (the plant, the rig, the controller, the signals), on inputs drawn by hypothesis: the same result, or the same exception where Python raises
(ZeroDivisionError, ValueError, OverflowError). The Python stays the readable truth."""
import ctypes
import sys

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from support import native_lib
from support.native_lib import (PY_ERRORS, ControllerParams, CylinderParams, History, RigParams, call, compile_library, history,
                        python, same)
from pneucosim.builtin import build as fmus

sys.path.insert(0, str(fmus.FMU_SRC))
import cylinder  # noqa: E402
import rig  # noqa: E402
import signal_math  # noqa: E402
import smc  # noqa: E402

sys.path.remove(str(fmus.FMU_SRC))

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the C physics is compiled on Linux")

EXAMPLES = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
anything = st.floats(allow_nan=True, allow_infinity=True)
finite = st.floats(allow_nan=False, allow_infinity=False)
moderate = st.floats(-1e3, 1e3)
special = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, float("inf"), float("-inf"), float("nan")])
value = st.one_of(moderate, special, anything)
cylinder_params = st.builds(cylinder.CylinderParams, *([st.one_of(moderate, special)] * 7))
paper_like = st.builds(cylinder.CylinderParams, st.floats(1, 100), st.floats(0, 100), st.floats(1, 20),
                       st.floats(0, 5), st.floats(-300, 300), st.floats(1, 50), st.floats(0, 200))


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    return compile_library(tmp_path_factory.mktemp("physics"))


def c_params(p):
    return ctypes.byref(CylinderParams(*p))


def agree(py, c):
    """Python's (result, error) against C's: the same error, or no error and equal bits."""
    (py_value, py_error), (c_value, c_error) = py, c
    assert py_error == c_error, (py_error, c_error)
    if py_error is None:
        values = py_value if isinstance(py_value, tuple) else (py_value,)
        c_values = c_value if isinstance(c_value, tuple) else (c_value,)
        assert all(same(a, b) for a, b in zip(values, c_values)), (values, c_values)


@EXAMPLES
@given(y=value, v=value, M=value, t=value, u=value, p=cylinder_params)
def test_plant_right_hand_side(lib, y, v, M, t, u, p):
    agree(python(cylinder.mass, y, p), call(lib.pc_mass, y, c_params(p)))
    agree(python(cylinder.friction, M, v, p), call(lib.pc_friction, M, v, c_params(p)))
    agree(python(cylinder.disturbance, t, y, p), call(lib.pc_disturbance, t, y, c_params(p)))
    agree(python(cylinder.acceleration, t, y, v, u, p), call(lib.pc_acceleration, t, y, v, u, c_params(p)))


def c_advance(function, *head, y, v, tail, p):
    y_c, v_c = ctypes.c_double(y), ctypes.c_double(v)
    err = ctypes.c_int(0)
    function(*head, ctypes.byref(y_c), ctypes.byref(v_c), *tail, c_params(p), ctypes.byref(err))
    return (y_c.value, v_c.value), {0: None, 1: "ZeroDivisionError", 2: "ValueError", 3: "OverflowError",
                                    4: "OverflowError", 5: "ValueError"}[err.value]


@EXAMPLES
@given(t=st.one_of(moderate, special), y=value, v=value, u=value, dt=st.one_of(st.floats(0, 1), special),
       p=st.one_of(paper_like, cylinder_params))
def test_rk4_step(lib, t, y, v, u, dt, p):
    agree(python(cylinder.rk4_step, t, y, v, u, dt, p), c_advance(lib.pc_rk4_step, t, y=y, v=v, tail=(u, dt), p=p))


@EXAMPLES
@given(t=st.floats(0, 100), y=st.floats(-5, 5), v=st.floats(-50, 50), u=st.floats(-1e5, 1e5),
       h=st.floats(1e-5, 0.05), max_step=st.floats(1e-4, 0.1), p=paper_like)
def test_advance_over_a_communication_step(lib, t, y, v, u, h, max_step, p):
    agree(python(cylinder.substeps, h, max_step), call(lib.pc_substeps, h, max_step))
    agree(python(cylinder.advance, t, y, v, u, h, max_step, p),
          c_advance(lib.pc_advance, t, y=y, v=v, tail=(u, h, max_step), p=p))


def delayed_history(start, h, inputs):
    return [(start + k * h, u) for k, u in enumerate(inputs)]


@EXAMPLES
@given(start=st.floats(0, 10), h=st.floats(1e-4, 0.01), inputs=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=12),
       tau_steps=st.floats(0.01, 6), s_steps=st.floats(-2, 14), max_step=st.floats(1e-4, 0.01), p=paper_like,
       y=st.floats(-5, 5), v=st.floats(-50, 50))
def test_dead_time_buffer_and_delayed_advance(lib, start, h, inputs, tau_steps, s_steps, max_step, p, y, v):
    from collections import deque
    pairs = delayed_history(start, h, inputs)
    tau, s = tau_steps * h, start + s_steps * h
    assert same(cylinder.applied_input(pairs, s), lib.pc_applied_input(ctypes.byref(history(pairs)), s))
    t = pairs[-1][0]
    kept = list(cylinder.prune_history(deque(pairs), t, tau))
    c_hist = history(pairs)
    lib.pc_prune_history(ctypes.byref(c_hist), t, tau)
    assert [(c_hist.t[c_hist.head + i], c_hist.u[c_hist.head + i]) for i in range(c_hist.count)] == kept
    agree(python(cylinder.advance_delayed, t, y, v, kept, tau, h, max_step, p),
          c_advance(lib.pc_advance_delayed, t, y=y, v=v, tail=(ctypes.byref(history(kept)), tau, h, max_step), p=p))


def test_the_ring_buffer_wraps_and_grows_like_a_deque(lib):
    """The plant's history is a ring: after pruning at the front and growing at the back it still
    holds the deque's items in order (compared through applied_input at every instant)."""
    from collections import deque
    hist, pairs = History(), deque()  # empty: the C code allocates (and frees) its arrays
    lib.pc_history_append.argtypes = [ctypes.POINTER(History), ctypes.c_double, ctypes.c_double]
    lib.pc_history_free.argtypes = [ctypes.POINTER(History)]
    for k in range(200):
        pair = (k * 0.5, float(k % 7) - 3.0)
        assert lib.pc_history_append(ctypes.byref(hist), *pair) == 0
        pairs.append(pair)
        lib.pc_prune_history(ctypes.byref(hist), pair[0], 3.3)
        cylinder.prune_history(pairs, pair[0], 3.3)
        assert hist.count == len(pairs)
        for s in (pair[0] - 4.0, pair[0] - 3.3, pair[0] - 1.0, pair[0]):
            assert same(cylinder.applied_input(pairs, s), lib.pc_applied_input(ctypes.byref(hist), s))
    lib.pc_history_free(ctypes.byref(hist))


controller_params = st.builds(smc.ControllerParams, *([st.one_of(moderate, special)] * 11), st.sampled_from([0, 1]))


def c_controller(c):
    return ctypes.byref(ControllerParams(*c))


@EXAMPLES
@given(y=value, v=value, r=value, ym=value, vm=value, c=controller_params)
def test_each_law_on_one_sample(lib, y, v, r, ym, vm, c):
    e, de = y - ym, v - vm
    assert same(smc.sat(y), lib.pc_sat(y))
    assert same(smc.surface(e, de, c.c1), lib.pc_surface(e, de, c.c1))
    assert same(smc.bound(y, v, r, ym, vm, de, c), lib.pc_bound(y, v, r, ym, vm, de, c_controller(c)))
    agree(python(smc.switching, y, c), call(lib.pc_switching, y, c_controller(c)))
    py = python(smc.control, y, v, r, ym, vm, c)
    sample, error = call(lib.pc_control, y, v, r, ym, vm, c_controller(c))
    agree(py, ((sample.u, sample.e, sample.S, sample.w), error))


@EXAMPLES
@given(am1=st.one_of(st.floats(1e-3, 1e4), special), am2=st.one_of(st.floats(1e-3, 1e4), special),
       h=st.one_of(st.floats(1e-7, 10), special), ym=value, vm=value, r=value, bm=st.one_of(moderate, special))
def test_reference_model(lib, am1, am2, h, ym, vm, r, bm):
    phi = (ctypes.c_double * 4)()
    err = ctypes.c_int(0)
    lib.pc_transition_matrix(am1, am2, h, phi, ctypes.byref(err))
    py = python(smc.transition_matrix, am1, am2, h)
    agree((None if py[0] is None else tuple(x for row in py[0] for x in row), py[1]),
          (tuple(phi), {0: None, 2: "ValueError", 3: "OverflowError", 1: "ZeroDivisionError"}[err.value]))
    if py[1] is None:
        y_c, v_c = ctypes.c_double(ym), ctypes.c_double(vm)
        err = ctypes.c_int(0)
        lib.pc_reference_step(ctypes.byref(y_c), ctypes.byref(v_c), r, phi, am1, bm, ctypes.byref(err))
        agree(python(smc.reference_step, ym, vm, r, py[0], am1, bm),
              ((y_c.value, v_c.value), {0: None, 1: "ZeroDivisionError"}[err.value]))


@EXAMPLES
@given(t=value, a=st.one_of(moderate, special), b=st.one_of(moderate, special), c=st.one_of(moderate, special),
       d=st.one_of(moderate, special), e=st.one_of(moderate, special))
def test_each_signal_kind(lib, t, a, b, c, d, e):
    agree(python(signal_math.sine, t, a, b, c, d), call(lib.pc_sine, t, a, b, c, d))
    assert same(signal_math.step(t, a, b, c), lib.pc_step(t, a, b, c))
    agree(python(signal_math.pulse, t, a, b, c, d, e), call(lib.pc_pulse, t, a, b, c, d, e))
    agree(python(signal_math.grid_time, a, t, b), call(lib.pc_grid_time, a, t, b))


@EXAMPLES
@given(t=st.one_of(moderate, special), steps=st.lists(st.floats(1e-3, 10), min_size=1, max_size=16),
       values=st.lists(st.one_of(moderate, special), min_size=16, max_size=16), t0=moderate,
       interpolation=st.sampled_from([0, 1]))
def test_table_signal(lib, t, steps, values, t0, interpolation):
    times = [t0]
    for dt in steps[1:]:
        times.append(times[-1] + dt)
    values = values[:len(times)]
    c_times, c_values = (ctypes.c_double * len(times))(*times), (ctypes.c_double * len(times))(*values)
    agree(python(signal_math.table, t, times, values, interpolation),
          call(lib.pc_table, t, c_times, c_values, len(times), interpolation))


model_params = st.builds(smc.ControllerParams, *([st.one_of(moderate, special)] * 11), st.sampled_from([2, 3]),
                         st.one_of(st.floats(1, 200), special), st.one_of(st.floats(1, 20), special),
                         st.one_of(st.floats(0.01, 1), special), st.one_of(st.floats(0, 6), st.sampled_from([0.0, 1.0, 2.0])),
                         st.one_of(st.just(0.0), st.floats(0, 1e4), special))
commands = st.lists(st.one_of(moderate, special), min_size=2, max_size=9)


def doubles(values):
    return (ctypes.c_double * len(values))(*values)


@EXAMPLES
@given(D=st.one_of(st.floats(0, 20), special, anything), x=value, U=value, w=value, c=model_params,
       sent=commands, f=st.one_of(st.floats(0, 1), special))
def test_the_pieces_of_the_sampling_aware_laws(lib, D, x, U, w, c, sent, f):
    q_c, f_c, err = ctypes.c_double(), ctypes.c_double(), ctypes.c_int(0)
    lib.pc_delay_split(D, ctypes.byref(q_c), ctypes.byref(f_c), ctypes.byref(err))
    agree(python(smc.delay_split, D), ((q_c.value, f_c.value), PY_ERRORS[err.value]))
    assert same(smc.clip(x, U), lib.pc_clip(x, U))
    agree(python(smc.command_bound, w, c), call(lib.pc_command_bound, w, c_controller(c)))
    assert same(smc.pending(sent, f), lib.pc_pending(doubles(sent), len(sent), f))
    assert same(smc.applied(sent, f), lib.pc_applied(doubles(sent), f))


@EXAMPLES
@given(S=value, psi=value, S_prev=value, ubar=value, hb=st.one_of(st.floats(1e-8, 1e-2), special), lam=value,
       pend=value, D=st.one_of(st.floats(0, 6), special), U=value)
def test_the_estimate_and_both_commands(lib, S, psi, S_prev, ubar, hb, lam, pend, D, U):
    assert same(smc.estimate(psi, S, S_prev, ubar, hb, lam), lib.pc_estimate(psi, S, S_prev, ubar, hb, lam))
    agree(python(smc.implicit_command, S, pend, hb, U), call(lib.pc_implicit_command, S, pend, hb, U))
    agree(python(smc.equivalent_command, S, psi, pend, D, hb, U), call(lib.pc_equivalent_command, S, psi, pend, D, hb, U))


@EXAMPLES
@given(y=value, v=value, r=value, ym=value, vm=value, c=model_params, h=st.one_of(st.floats(1e-6, 1e-2), special),
       S_prev=st.one_of(st.none(), value), psi=value, data=st.data())
def test_one_sample_of_the_sampling_aware_laws(lib, y, v, r, ym, vm, c, h, S_prev, psi, data):
    """measure and model_law as the controller calls them, with a command buffer of q + 2 items."""
    e, S, w = smc.measure(y, v, r, ym, vm, c)
    sample = lib.pc_measure(y, v, r, ym, vm, c_controller(c))
    assert all(same(a, b) for a, b in zip((e, S, w), (sample.e, sample.S, sample.w)))
    q = int(smc.delay_split(c.loop_delay)[0])
    sent = data.draw(st.lists(st.one_of(moderate, special), min_size=q + 2, max_size=q + 2))
    c_psi, err = ctypes.c_double(psi), ctypes.c_int(0)
    u = lib.pc_model_law(S, w, h, c_controller(c), S_prev is not None, 0.0 if S_prev is None else S_prev,
                         ctypes.byref(c_psi), doubles(sent), len(sent), ctypes.byref(err))
    agree(python(smc.model_law, S, w, h, c, S_prev, psi, sent), ((u, c_psi.value), PY_ERRORS[err.value]))


@EXAMPLES
@given(x=value, quantum=st.one_of(st.floats(1e-6, 10), special, anything))
def test_quantization(lib, x, quantum):
    agree(python(cylinder.quantize, x, quantum), call(lib.pc_quantize, x, quantum))


@pytest.mark.parametrize("x, quantum", [(1.0, 5e-324), (-1e300, 1e-300), (float("nan"), 1e-3), (float("inf"), 1e-3)])
def test_quantize_keeps_x_where_x_over_the_quantum_is_not_finite(lib, x, quantum):
    """A quantum below x's own resolution (or an x that is not finite) rounds nothing, in both kinds:
    the plant's exit from initialisation failed on it (round(inf)), which the misuse fuzzer found."""
    assert same(cylinder.quantize(x, quantum), x)
    agree(python(cylinder.quantize, x, quantum), call(lib.pc_quantize, x, quantum))


# The rig (rig.py <-> rig.c): its parameters either anything (for the pieces, errors included) or
# near the baseline (for whole steps, which must stay in the reals to compare more than an error).
rig_any = st.builds(rig.RigParams, *([st.one_of(moderate, special)] * 29))
rig_like = st.builds(rig.RigParams, *(st.floats(0.5 * b, 2.0 * b) for b in rig.BASELINE_RIG[:-1]),
                     st.sampled_from([0.0, 1.0, 12.0, 52.0]))
rig_state = st.tuples(*([value] * 9))
poppet = st.floats(-1.5, 1.5)
near_rest = st.tuples(st.floats(0.0, 0.3), st.floats(-0.5, 0.5), st.floats(1.2e5, 6.5e5), st.floats(1.2e5, 6.5e5),
                      st.floats(-1e-4, 1e-4), poppet, st.floats(-50, 50), poppet, st.floats(-50, 50))


def rp(p):
    return ctypes.byref(RigParams(*p))


def rd(p):
    """The C derived quantities of p (rig.derived's, compared in test_rig_pieces)."""
    return ctypes.byref(call(native_lib.pc_lib.pc_rig_derive, rp(p))[0])


def c_state(function, state, *args):
    """(the state after the C function, its exception class) for a function that updates a state array."""
    arr, err = (ctypes.c_double * 9)(*state), ctypes.c_int(0)
    function(arr, *args, ctypes.byref(err))
    return tuple(arr), PY_ERRORS[err.value]


@pytest.fixture(scope="module", autouse=True)
def _lib_for_helpers(lib):
    native_lib.pc_lib = lib


@EXAMPLES
@given(p=st.one_of(rig_any, rig_like), u=value, pc=value, p1=value, p2=value, sigma=value, pi_=value, r=value,
       b=value, v=value, z=value, x=value)
def test_rig_pieces(lib, p, u, pc, p1, p2, sigma, pi_, r, b, v, z, x):
    py_d, c_d = python(rig.derived, p), call(lib.pc_rig_derive, rp(p))
    agree(py_d, (tuple(getattr(c_d[0], f) for f in rig.Derived._fields), c_d[1]))
    assert same(rig.clip(x, u, pc), lib.pc_rig_clip(x, u, pc))
    agree(python(rig.dac, pc, p), call(lib.pc_rig_dac, pc, rp(p)))
    agree(python(rig.flow_function, r, b), call(lib.pc_rig_flow_function, r, b))
    agree(python(rig.mass_flow, sigma, pi_, p), call(lib.pc_rig_mass_flow, sigma, pi_, rp(p)))
    agree(python(rig.stribeck, v, p), call(lib.pc_rig_stribeck, v, rp(p)))
    dz = ctypes.c_double()
    f, error = call(lib.pc_rig_lugre, v, z, rp(p), ctypes.byref(dz))
    agree(python(rig.lugre, v, z, p), ((dz.value, f), error))
    assert same(rig.position_mm(x, u, p), lib.pc_rig_position_mm(x, u, rp(p)))
    if py_d[1] is None:
        d = py_d[0]
        assert same(rig.pneumatic_force(p1, p2, p, d), lib.pc_rig_pneumatic_force(p1, p2, rp(p), rd(p)))
        c1, c2 = ctypes.c_double(), ctypes.c_double()
        error = call(lib.pc_rig_commands, u, rp(p), rd(p), ctypes.byref(c1), ctypes.byref(c2))[1]
        agree(python(rig.commands, u, p, d), ((c1.value, c2.value), error))
        rest = (ctypes.c_double * 9)()
        lib.pc_rig_rest_state(rp(p), rd(p), rest)
        assert all(same(a, c) for a, c in zip(rig.rest_state(p, d), rest))


@pytest.mark.parametrize("case, function, args, error", [
    ("lugre: g = F_c + (F_s - F_c)*shape = 0", "lugre", (0.01, 1e-6, {"F_s": 0.0, "F_c": 0.0}), "ZeroDivisionError"),
    ("lugre: v_s = 0", "lugre", (0.01, 0.0, {"v_s": 0.0}), "ZeroDivisionError"),
    ("mass_flow: exhausting a chamber at pi_ = 0", "mass_flow", (-0.5, 0.0, {}), "ZeroDivisionError"),
    ("mass_flow: p_supply = 0", "mass_flow", (0.5, 2e5, {"p_supply": 0.0}), "ZeroDivisionError"),
    ("dac: 2.0 ** dac_bits overflows", "dac", (3e5, {"dac_bits": 2000.0}), "OverflowError"),
    ("dac: 2.0 ** dac_bits - 1 = 0", "dac", (3e5, {"dac_bits": 1e-300}), "ZeroDivisionError"),
    ("derived: A1 = 0", "derived", ({"bore": 0.0},), "ZeroDivisionError"),
    ("derivatives: M0 = 0", "derivatives", ({"M0": 0.0},), "ZeroDivisionError"),
    ("derivatives: dp_band = 0", "derivatives", ({"dp_band": 0.0},), "ZeroDivisionError"),
])
def test_rig_errors_are_pythons(lib, case, function, args, error):
    """The errors Python raises in the rig's functions, raised by the C functions alike."""
    *head, changes = args
    p = rig.BASELINE_RIG._replace(**changes)
    if function == "derived":
        py, c = python(rig.derived, p), call(lib.pc_rig_derive, rp(p))
    elif function == "derivatives":
        state = (0.1, 0.02, 3e5, 2e5, 1e-6, 0.1, 0.0, -0.1, 0.0)
        py = python(rig.derivatives, state, 4e5, 3e5, p, rig.derived(p))
        c = c_state(lambda arr, *rest: lib.pc_rig_derivatives(arr, 4e5, 3e5, rp(p), rd(p), arr, *rest), state)
    else:
        py = python(getattr(rig, function), *head, p)
        out = (ctypes.byref(ctypes.c_double()),) if function == "lugre" else ()
        c = call(getattr(lib, f"pc_rig_{function}"), *head, rp(p), *out)
    assert py[1] == c[1] == error, case


@EXAMPLES
@given(state=st.one_of(near_rest, rig_state), pc1=value, pc2=value, dt=st.one_of(st.floats(0, 1e-3), special),
       p=st.one_of(rig_like, rig_any))
def test_rig_derivatives_rk4_step_and_end_stop(lib, state, pc1, pc2, dt, p):
    d = python(rig.derived, p)[0]
    if d is None:
        return  # A1 = 0: no derived quantities to pass (test_rig_errors_are_pythons)
    rate = (ctypes.c_double * 9)()
    error = call(lib.pc_rig_derivatives, (ctypes.c_double * 9)(*state), pc1, pc2, rp(p), rd(p), rate)[1]
    agree(python(rig.derivatives, state, pc1, pc2, p, d), (tuple(rate), error))
    agree(python(rig.rk4_step, state, pc1, pc2, dt, p, d), c_state(lib.pc_rig_rk4_step, state, pc1, pc2, dt, rp(p), rd(p)))
    arr = (ctypes.c_double * 9)(*state)
    lib.pc_rig_end_stop(arr, rp(p))
    assert all(same(a, c) for a, c in zip(rig.end_stop(state, p), arr))


@EXAMPLES
@given(state=near_rest, u=st.one_of(st.floats(-1e5, 1e5), special), h=st.floats(1e-5, 2e-3),
       max_step=st.floats(2e-6, 1e-4), p=rig_like)
def test_rig_advance_over_a_communication_step(lib, state, u, h, max_step, p):
    agree(python(rig.advance, state, u, h, max_step, p), c_state(lib.pc_rig_advance, state, u, h, max_step, rp(p)))


@EXAMPLES
@given(start=st.floats(0, 10), h=st.floats(1e-4, 2e-3), inputs=st.lists(st.floats(-1e5, 1e5), min_size=1, max_size=8),
       tau_steps=st.floats(0.01, 4), max_step=st.floats(2e-5, 1e-3), p=rig_like, state=near_rest)
def test_rig_advance_delayed(lib, start, h, inputs, tau_steps, max_step, p, state):
    from collections import deque
    pairs = delayed_history(start, h, inputs)
    tau, t = tau_steps * h, pairs[-1][0]
    kept = list(cylinder.prune_history(deque(pairs), t, tau))
    agree(python(rig.advance_delayed, t, state, kept, tau, h, max_step, p),
          c_state(lambda arr, *rest: lib.pc_rig_advance_delayed(t, arr, ctypes.byref(history(kept)), *rest), state,
                  tau, h, max_step, rp(p)))


PIECE = ctypes.CFUNCTYPE(None, ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_void_p,
                         ctypes.POINTER(ctypes.c_int))


@EXAMPLES
@given(start=st.floats(0, 10), h=st.floats(1e-4, 0.01), inputs=st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=12),
       tau_steps=st.floats(0.01, 6), max_step=st.floats(1e-4, 0.01))
def test_held_pieces_are_cylinders(lib, start, h, inputs, tau_steps, max_step):
    """pc_held_pieces hands out cylinder.held_pieces' pieces (start, length, u), in order: both plants'
    delayed steps go through them."""
    from collections import deque
    pairs = delayed_history(start, h, inputs)
    tau, t = tau_steps * h, pairs[-1][0]
    kept = list(cylinder.prune_history(deque(pairs), t, tau))
    pieces = []
    collect = PIECE(lambda s, length, u, _plant, _err: pieces.append((s, length, u)))
    err = ctypes.c_int(0)
    lib.pc_held_pieces(t, ctypes.byref(history(kept)), tau, h, max_step, ctypes.cast(collect, ctypes.c_void_p), None,
                       ctypes.byref(err))
    expected = list(cylinder.held_pieces(t, kept, tau, h, max_step))
    assert err.value == 0 and len(pieces) == len(expected)
    assert all(same(a, b) for got, want in zip(pieces, expected) for a, b in zip(got, want))
