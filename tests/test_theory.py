"""The sampled-data limit of the boundary layer: hand calculations, Jury vs roots, the bisection."""
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import pneucosim
from pneucosim.analysis.theory import theory
from pneucosim.analysis.theory.numerics import bisect_boundary
from pneucosim.config import scenario
from pneucosim.fmu_src import cylinder, smc
from support.paths import SCENARIOS as SCENARIO_DIR

PLANT, CTRL = cylinder.PAPER_CYLINDER, smc.PAPER_CONTROLLER


def SINE(t):
    """The paper's reference input r(t) = sin(0.5·π·t)."""
    return math.sin(0.5 * math.pi * t)


def _error_matrix(G, gamma, h, coupling):
    """The one-step matrix of the ZOH error recursion, written from scratch (state e, ė[, S_(k−1)])."""
    g, c1 = G / h, gamma / h
    beta = np.array([h * h / 2, h])
    phi = np.array([[1.0, h], [0.0, 1.0]])
    if coupling == "none":
        return phi - g * np.outer(beta, [c1, 1.0])
    A = np.zeros((3, 3))
    A[:2, :2] = phi
    A[:2, 2] = -g * beta
    A[2, :2] = [c1, 1.0]  # the next step's held sample is today's S
    return A


@pytest.mark.parametrize("coupling", ["none", "delay"])
@pytest.mark.parametrize("G,h", [(0.3, 1e-3), (1.2, 1e-2), (1.9, 1e-4), (2.5, 5e-3)])
def test_characteristic_polynomial_is_the_recursion(coupling, G, h):
    gamma = 2.0 * h
    roots = np.sort_complex(np.roots(theory.characteristic(G, gamma, coupling)))
    eig = np.sort_complex(np.linalg.eigvals(_error_matrix(G, gamma, h, coupling)))
    assert np.allclose(roots, eig, atol=1e-9)
    assert theory.spectral_radius(G, gamma, coupling)[0] == pytest.approx(np.max(np.abs(eig)), rel=1e-9)


@pytest.mark.parametrize("gamma", [1e-6, 1e-3, 0.02, 0.1, 0.3])
def test_critical_gain_is_the_jury_limit(gamma):
    for coupling in ("none", "delay"):
        G = theory.critical_gain(gamma, coupling)
        assert theory.jury_stable(theory.characteristic(G * (1 - 1e-7), gamma, coupling))
        assert not theory.jury_stable(theory.characteristic(G * (1 + 1e-7), gamma, coupling))
        assert theory.spectral_radius(G, gamma, coupling)[0] == pytest.approx(1.0, abs=1e-7)


def test_limit_modes_flip_without_delay_and_rotate_by_60_degrees_with_it():
    gamma = 2e-4
    roots = np.roots(theory.characteristic(2.0, gamma, "none"))
    assert np.min(np.abs(roots + 1.0)) < 1e-12  # z = −1: S alternates every step
    roots = np.roots(theory.characteristic(theory.critical_gain(gamma, "delay"), gamma, "delay"))
    top = roots[np.argmax(np.abs(roots))]
    assert abs(np.angle(top)) == pytest.approx(math.pi / 3, abs=1e-3)  # period ≈ 6 steps
    assert theory.critical_gain(gamma, "delay") == pytest.approx(1 - gamma / 2, abs=gamma ** 2 * 2)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-3, 3, allow_nan=False), min_size=2, max_size=5))
def test_jury_agrees_with_numpy_roots(tail):
    coeffs = [1.0] + tail
    radius = np.max(np.abs(np.roots(coeffs)))
    assume(abs(radius - 1.0) > 1e-6)
    assert theory.jury_stable(coeffs) == (radius < 1.0)


def test_constant_mass_and_bound_give_the_hand_calculation():
    """r = 0 from rest: ym ≡ 0, so M = M0 and w = q1·p + q2·fs along the run (ė = 0 assumed)."""
    plant = PLANT._replace(M1=0.0)
    bK = plant.gain / plant.M0 * (CTRL.q1 * CTRL.p + CTRL.q2 * CTRL.fs) / CTRL.q1
    for h in (1e-5, 1e-3, 1e-2):
        none = theory.delta_min_theory(h, plant, CTRL, "gauss-seidel", lambda t: 0.0, (0.0, 1.0))
        delay = theory.delta_min_theory(h, plant, CTRL, "jacobi", lambda t: 0.0, (0.0, 1.0))
        gamma = CTRL.c1 * h
        assert none == pytest.approx(bK * h / 2, rel=1e-12)
        assert delay == pytest.approx(bK * h * (1 - gamma / 2) ** 2 / (1 - 1.5 * gamma), rel=1e-12)


def test_paper_case_peaks_at_the_mass_minimum_and_scales_with_h():
    window = (1.0, 3.0)
    d = {h: theory.delta_min_theory(h, PLANT, CTRL, "none", SINE, window, start=0.0) for h in (1e-4, 1e-3)}
    assert d[1e-3] / d[1e-4] == pytest.approx(10.0, rel=2e-3)
    s = theory.samples(((0.0, PLANT, CTRL),), SINE, 0.0, 3.0, 1e-3)
    delta, k = theory.delta_min_from(s, 1e-3, "none", window)
    assert abs(s.ym[k]) < 2e-3 and 2.2 < s.t[k] < 2.3  # the descending zero crossing of ym
    ratio = theory.delta_min_from(s, 1e-3, "delay", window)[0] / delta
    assert ratio == pytest.approx(2.0 / theory.critical_gain(2e-3, "delay"), rel=1e-12)


def test_time_varying_model_stays_below_the_frozen_limit():
    s = theory.samples(((0.0, PLANT, CTRL),), SINE, 0.0, 3.0, 1e-3)
    for coupling in ("none", "delay"):
        frozen, _ = theory.delta_min_from(s, 1e-3, coupling, (1.0, 3.0))
        assert not theory.model_chatters(s, 1.01 * frozen, 1e-3, coupling, (1.0, 3.0))
        assert theory.model_chatters(s, 0.5 * frozen, 1e-3, coupling, (1.0, 3.0))
        assert theory.growth_exponent(s, 1.01 * frozen, 1e-3, coupling, (1.0, 3.0)) == 0.0
        assert theory.growth_exponent(s, 0.9 * frozen, 1e-3, coupling, (1.0, 3.0)) > 0.0


def test_theory_for_reads_the_scenario(paper_raw):
    paper_raw["fmus"]["plant"]["parameters"] = {"M0": 40.0}
    paper_raw["metrics"]["transient"] = 1.0
    s = scenario.parse(paper_raw)
    result = theory.theory_for(s)
    direct = theory.delta_min_theory(1e-3, PLANT._replace(M0=40.0), CTRL._replace(delta=25.0), "none", SINE,
                                     (1.0, 2.0), start=0.0)
    assert result["delta_min"] == direct and result["coupling"] == "none"
    assert theory.theory_for(s, coupling="jacobi")["delta_min"] > 1.9 * direct


def test_coupling_names():
    assert [theory.coupling_of(n) for n in ("none", "delay", "gauss-seidel", "jacobi", "plant-first")] == \
        ["none", "delay", "none", "delay", "none"]
    with pytest.raises(ValueError, match="coupling"):
        theory.coupling_of("euler")


@settings(max_examples=100, deadline=None)
@given(boundary=st.floats(1e-4, 1e4), lo_f=st.floats(1.01, 100), hi_f=st.floats(1.01, 100),
       tol=st.sampled_from([0.02, 0.005, 0.1]))
def test_bisection_brackets_a_monotone_boundary(boundary, lo_f, hi_f, tol):
    calls = []

    def chattering(delta):
        calls.append(delta)
        return delta < boundary

    result = bisect_boundary(chattering, boundary / lo_f, boundary * hi_f, tol)
    assert result.lo < boundary <= result.hi
    assert result.hi / result.lo <= 1 + tol
    halvings = max(0, math.ceil(math.log2(math.log(lo_f * hi_f) / math.log1p(tol))))
    assert result.calls == len(calls) <= 2 + halvings
    assert abs(math.log(result.value / boundary)) <= math.log1p(tol)


def test_bisection_rejects_a_bad_bracket():
    with pytest.raises(ValueError, match="does not chatter"):
        bisect_boundary(lambda d: d < 1.0, 2.0, 4.0)
    with pytest.raises(ValueError, match="chatters"):
        bisect_boundary(lambda d: d < 10.0, 2.0, 4.0)
    with pytest.raises(ValueError, match="lo < hi"):
        bisect_boundary(lambda d: True, 4.0, 2.0)


# Dead time: D = coupling delay + τ/h steps (analysis/theory/deadtime.py, docs/theory.md §10)

def _lagged_matrix(G, gamma, h, D):
    """The one-step matrix written from scratch for a delay D = q + f: state (e, ė, S_k−1 ... S_k−q−1)."""
    q = math.floor(D + 1e-9)
    f = D - q if D - q > 1e-9 else 0.0
    g, c1, alpha = G / h, gamma / h, 1.0 - f
    n = 3 + q
    A = np.zeros((n, n))
    A[0, :2], A[1, :2] = [1.0, h], [0.0, 1.0]
    for lag, weight_e, weight_v in ((q, h * h / 2 * alpha ** 2, h * alpha), (q + 1, h * h / 2 * (1 - alpha ** 2), h * f)):
        row_S = np.zeros(n)
        if lag == 0:
            row_S[:2] = [c1, 1.0]
        else:
            row_S[1 + lag] = 1.0
        A[0] -= g * weight_e * row_S
        A[1] -= g * weight_v * row_S
    A[2, :2] = [c1, 1.0]
    for j in range(3, n):
        A[j, j - 1] = 1.0
    return A


@pytest.mark.parametrize("D", [0.0, 0.125, 0.3, 1.0, 1.5, 2.25, 3.0])
@pytest.mark.parametrize("G,h", [(0.3, 1e-3), (1.2, 1e-2), (0.9, 1e-4)])
def test_dead_time_polynomial_is_the_recursion(D, G, h):
    from pneucosim.analysis.theory import deadtime
    gamma = 2.0 * h
    p = deadtime.characteristic(G, gamma, D)
    for A in (_lagged_matrix(G, gamma, h, D), deadtime.step_matrix(G, gamma, h, D)):
        eig = np.linalg.eigvals(A)
        # the matrix may carry extra zero eigenvalues (an unused lag); P(z)·z^k has the same spectrum
        padded = np.concatenate([p, np.zeros(len(eig) + 1 - len(p))])
        assert np.allclose(np.sort_complex(np.roots(padded)), np.sort_complex(eig), atol=1e-6)


@pytest.mark.parametrize("gamma", [1e-6, 2e-3, 0.02])
def test_dead_time_critical_gain_is_the_jury_limit_and_extends_both_couplings(gamma):
    from pneucosim.analysis.theory import deadtime
    assert deadtime.critical_gain(gamma, 0.0) == pytest.approx(theory.critical_gain(gamma, "none"), rel=1e-8)
    assert deadtime.critical_gain(gamma, 1.0) == pytest.approx(theory.critical_gain(gamma, "delay"), rel=1e-8)
    for D in (0.125, 0.25, 0.5, 0.75, 1.5, 2.0):
        G = deadtime.critical_gain(gamma, D)
        assert deadtime.spectral_radius(G * (1 - 1e-6), gamma, D) < 1.0 < deadtime.spectral_radius(G * (1 + 1e-6), gamma, D)
        if D < 1:  # the closed form of the first-order approximation, hand-derived
            hand = 2 / (1 - 2 * D) if D <= 0.25 else 1 / D
            assert G == pytest.approx(hand, rel=5 * gamma + 1e-6)


def test_a_quarter_step_of_dead_time_halves_the_frozen_limit():
    s = theory.samples(((0.0, PLANT, CTRL),), SINE, 0.0, 3.0, 1e-4)
    base, _ = theory.delta_min_from(s, 1e-4, "none", (1.0, 3.0))
    quarter, _ = theory.delta_min_from(s, 1e-4, "none", (1.0, 3.0), dead_time=0.25e-4)
    assert quarter / base == pytest.approx(0.5, rel=1e-3)


def test_model_with_one_step_dead_time_is_the_jacobi_model():
    s = theory.samples(((2.0, PLANT, CTRL),), SINE, 2.0, 2.6, 1e-4, 0.36408470731519615, -1.4001923912969187)
    for delta in (1.0, 1.3):
        gs = theory.surface_model(s, delta, 1e-4, "none", dead_time=1e-4)
        jacobi = theory.surface_model(s, delta, 1e-4, "delay")
        assert np.max(np.abs(gs - jacobi)) <= 1e-12 * max(1.0, np.max(np.abs(jacobi)))


def test_theory_for_reads_the_plants_dead_time(paper_raw):
    paper_raw["fmus"]["plant"]["parameters"] = {"dead_time": 2.5e-4}
    s = scenario.parse(paper_raw)
    result = theory.theory_for(s)
    samples = theory.samples(((0.0, PLANT, CTRL._replace(delta=25.0)),), SINE, 0.0, 2.0, 1e-3)
    assert result["dead_time"] == 2.5e-4
    assert result["delta_min"] == theory.delta_min_from(samples, 1e-3, "none", (0.5, 2.0), dead_time=2.5e-4)[0]
    assert result["gh_crit"] == pytest.approx(4.0, rel=2e-3)  # a quarter step: the flip limit doubles


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 400), seed=st.integers(0, 2**31), D=st.sampled_from([0.0, 0.25, 1.0, 1.5, 2.0, 3.75]),
       sign_law=st.booleans(), bound=st.booleans(), delta=st.floats(1e-3, 10.0))
def test_compiled_recursion_equals_the_python_loop_to_the_bit(n, seed, D, sign_law, bound, delta):
    """recursion.c restates deadtime.recursion's loop; with the same inputs it gives the same S and e."""
    from pneucosim.analysis.theory import deadtime
    rng = np.random.default_rng(seed)
    bK, sigma = rng.uniform(1e3, 1e6, n), rng.uniform(-2.0, 2.0, n)
    c1 = np.full(n, 2.0)
    extra = (rng.uniform(50.0, 500.0, n), rng.uniform(-3.0, 3.0, n), np.full(n, 0.4)) if bound else (None,) * 3
    runs = {}
    for loop in ("python", "c"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("PNEUCOSIM_KERNEL", loop)
            runs[loop] = deadtime.recursion(bK, sigma, c1, delta, 1e-4, D, sign_law, *extra)
    for python, compiled in zip(runs["python"], runs["c"]):
        assert python.shape == compiled.shape == (n,)
        assert np.array_equal(python, compiled, equal_nan=True)


SCENARIOS = sorted(p for p in SCENARIO_DIR.glob("*.yaml")
                   if not p.stem.startswith("sweep_")  # the sweeps are specs, not scenarios
                   and "fmu: PneumaticRig" not in p.read_text())  # the rig's theory linearises (theory/rig.py)


def _loop_samples(s, h, keep=None, block=True):
    """theory.samples of a scenario at step h: with the block signal (the C table), or without (the Python loop)."""
    from pneucosim.analysis.theory.loop import loop
    lp, m = loop(s), s.master
    pieces = tuple((p.start, p.plant, p.controller) for p in lp.pieces)
    return theory.samples(pieces, lp.r, m.start_time, m.stop_time, h, lp.x0[2], lp.x0[3],
                          lp.r_block if block else None, keep)


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_compiled_samples_equal_the_python_loop_to_the_bit(path):
    """cosim/vector.c's table of the perfect-tracking samples (fmu_src/c's formulas, the pieces of the
    events, the block signal) is the Python loop's, field for field; keep leaves the other fields out."""
    from dataclasses import fields

    from pneucosim.cosim import vector
    assert vector.available()[0]
    s = pneucosim.load(str(path))
    h = s.master.step * 7.3  # a step that puts the events between samples
    python, compiled = _loop_samples(s, h, block=False), _loop_samples(s, h)
    lean = _loop_samples(s, h, keep=theory.THEORY_FIELDS)
    for f in fields(theory.Samples):
        assert np.array_equal(getattr(python, f.name), getattr(compiled, f.name)), f.name
        kept = getattr(lean, f.name)
        assert (kept is None) == (f.name not in theory.THEORY_FIELDS)
        assert kept is None or np.array_equal(kept, getattr(python, f.name))


def test_compiled_samples_cross_chunks_and_pieces(monkeypatch):
    """A table longer than a chunk, with parameter events inside chunks and on a chunk's edge, a pulse r."""
    s = pneucosim.load(str(SCENARIOS[0].with_name("paper_fig6_experiment.yaml")))
    python = _loop_samples(s, 2e-3, block=False)
    monkeypatch.setattr(theory, "SAMPLES_CHUNK", 97)
    compiled = _loop_samples(s, 2e-3)
    assert len(python.t) > 10 * 97 and len(s.events) >= 1
    for name in ("t", "ym", "vm", "r", "bK", "c1", "sigma", "w", "q2ff"):
        assert np.array_equal(getattr(python, name), getattr(compiled, name)), name


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 600), seed=st.integers(0, 2**31), D=st.sampled_from([0.0, 0.25, 1.0, 1.5, 3.75]),
       delta=st.floats(1e-3, 10.0), w0=st.integers(0, 50), window=st.sampled_from([2, 3, 16, 27]))
def test_fused_burst_count_equals_the_count_over_the_stored_surface(n, seed, D, delta, w0, window):
    """recursion_burst (the recursion and the burst count in one C loop, no S kept) counts what
    burst_sign_changes counts over recursion's S after w0."""
    from pneucosim.analysis.theory import deadtime
    from pneucosim.cosim.metrics import burst_sign_changes
    rng = np.random.default_rng(seed)
    bK, sigma, c1 = rng.uniform(1e3, 1e7, n), rng.uniform(-2.0, 2.0, n), np.full(n, 2.0)
    S = deadtime.recursion(bK, sigma, c1, delta, 1e-4, D)[0]
    expected = burst_sign_changes(S[w0:], window)
    assert deadtime.recursion_burst(bK, sigma, c1, delta, 1e-4, D, w0, window) == expected
    assert deadtime.recursion_burst(bK, sigma, np.broadcast_to(2.0, n), delta, 1e-4, D, w0, window) == expected


def test_growth_exponent_and_window_limit_do_not_depend_on_the_chunks(monkeypatch):
    """growth_exponent's chunked spectral radii and delta_min_from's window sum and pick as one array does."""
    s = _loop_samples(pneucosim.load(str(SCENARIOS[0].with_name("boundary_paper.yaml"))), 1e-5)
    window = (2.1, 2.6)
    idx = np.nonzero((s.t >= window[0] - 1e-12) & (s.t <= window[1] + 1e-12))[0]
    values = s.bK[idx] * 1e-5 / theory.gain_limit(float(s.c1[0]) * 1e-5, "delay", 1e-5)
    assert theory.delta_min_from(s, 1e-5, "delay", window) == (float(values.max()), int(idx[np.argmax(values)]))
    d = float(values.max()) * 0.7
    k0 = int(idx[np.argmax(values)])
    rho = theory.spectral_radius(s.bK[k0:idx[-1] + 1] * 1e-5 / d, float(s.c1[k0]) * 1e-5, "delay")
    below = np.nonzero(rho <= 1.0)[0]
    expected = float(np.log(rho[:below[0] if len(below) else len(rho)]).sum())
    for chunk in (7, 4096, 10**9):
        monkeypatch.setattr(theory, "GROWTH_CHUNK", chunk)
        assert theory.growth_exponent(s, d, 1e-5, "delay", window) == expected
