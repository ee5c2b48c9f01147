"""The sampling-aware laws' theory (analysis/theory/laws.py) against hand calculations and the laws themselves;
the `pneucosim laws` study on a short case; `pneucosim design` and `validate` for these laws against the
theory computed here independently: the stable band from the characteristic polynomial of the linear
recursion S_(k+1) = S_k + ρ·v̄_k with the law written as a transfer function (not laws.step_matrix's
state matrix), the ρ = b/b̂ range from the reference model solved by scipy; the error constant against
co-simulation."""
import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
import yaml
from numpy.polynomial import polynomial as P
from scipy.integrate import solve_ivp

import pneucosim
from support.paths import SCENARIOS
from pneucosim import cli
from pneucosim.analysis.theory import laws
from pneucosim.errors import ScenarioError
from pneucosim.fmu_src import cylinder


@pytest.mark.parametrize("rho", [0.3, 0.9, 1.0, 1.3, 1.9])
def test_step_matrix_against_hand_polynomials(rho):
    """implicit, D = 0: z = 1 − ρ; D = 1 unpredicted: z² − z + ρ; equivalent λ = 1, D = 0:
    z² + (2ρ − 2)·z + 1 − ρ (written out from the recursions by hand)."""
    cases = [(("implicit", rho, 0.0), [1.0, rho - 1.0]), (("implicit", rho, 1.0, 0.0), [1.0, -1.0, rho]),
             (("equivalent", rho, 0.0, None, 1.0), [1.0, 2.0 * rho - 2.0, 1.0 - rho])]
    for args, poly in cases:
        assert laws.spectral_radius(*args) == pytest.approx(max(abs(np.roots(poly))), abs=1e-5)  # double roots


def test_bands_of_the_issue():
    assert laws.stable_band("implicit", 0.0)[1] == pytest.approx(2.0, abs=1e-6)
    assert laws.stable_band("implicit", 1.0, 0.0)[1] == pytest.approx(1.0, abs=1e-6)
    assert laws.stable_band("equivalent", 1.0, 0.0, lam=1.0) is None
    lo, hi = laws.stable_band("equivalent", 1.0, lam=1.0)
    assert (lo, hi) == pytest.approx((0.8, 1.25), abs=1e-6)
    lo, hi = laws.stable_band("equivalent", 1.0, lam=0.1)
    assert (round(lo, 3), round(hi, 3)) == (0.174, 1.826)
    for D in (0.0, 1.0, 2.0):  # assuming a step more delay than there is
        assert laws.stable_band("equivalent", D, D + 1.0, lam=0.1) is None


@pytest.mark.parametrize("rho,D,lam", [(1.0, 0.0, 0.1), (0.5, 1.0, 0.1), (0.4, 1.5, 0.1), (1.0, 0.5, 0.3)])
def test_error_constant_is_the_ramp_response_of_the_law(rho, D, lam):
    """S_k → κ·Δ under a disturbance ramp: the law itself (smc.model_law) on the linear plant."""
    n, slope = 3000, 1e-7
    S = ramp_loop(rho, D, lam, n, slope)
    assert S[-1] == pytest.approx(laws.error_constant(rho, D, lam=lam) * slope, rel=1e-6)


def ramp_loop(rho, D, lam, n, slope, hb=1e-3):
    from pneucosim.fmu_src import smc
    q, f = math.floor(D + 1e-9), D - math.floor(D + 1e-9)
    c = smc.PAPER_CONTROLLER._replace(law=3, estimator_gain=lam, loop_delay=D, q1=1.0, M_nominal=1.0, gain_nominal=hb)
    sent = [0.0] * (int(smc.delay_split(D)[0]) + 2)
    us, S, S_prev, est, out = [], 0.0, None, 0.0, []
    for k in range(n):
        u, est = smc.model_law(S, 1e12, 1.0, c, S_prev, est, sent)
        sent = sent[1:] + [u]
        us.append(u)
        old = us[k - q - 1] if k - q - 1 >= 0 else 0.0
        new = us[k - q] if k - q >= 0 else 0.0
        S_prev, S = S, S + rho * hb * (f * old + (1.0 - f) * new) + slope * k
        out.append(S)
    return out


@pytest.mark.integration
def test_the_laws_study_command(tmp_path, capsys, fmu_dir):
    code = cli.main(["laws", "scenarios/laws_study.yaml", "--steps", "1e-3,2e-3", "--algorithm", "gauss-seidel",
                     "--dead-times", "0", "--out", str(tmp_path / "laws"), "--json", "--set", "master.stop_time=6",
                     "--fmu-dir", str(fmu_dir)])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert len(data["rows"]) == 8 and {o["law"] for o in data["orders"]} == {"sat at δ_min", "sat at 1.2·δ_min",
                                                                              "implicit", "equivalent"}
    by = {(r["h"], r["law"]): r for r in data["rows"]}
    for h in (1e-3, 2e-3):
        assert by[(h, "sat at δ_min")]["error_ratio"] == 1.0 and not by[(h, "sat at δ_min")]["chattering"]
        assert by[(h, "equivalent")]["error_ratio"] < 0.1 and not by[(h, "equivalent")]["chattering"]
    order = {o["law"]: o["order"] for o in data["orders"]}
    assert order["equivalent"] > 1.8 and 0.8 < order["sat at δ_min"] < 1.2
    assert (tmp_path / "laws" / "laws.png").stat().st_size > 1000 and (tmp_path / "laws" / "report.md").exists()


def test_the_laws_study_refuses_an_existing_folder_before_it_runs(tmp_path, capsys):
    (tmp_path / "laws").mkdir()
    code = cli.main(["laws", "scenarios/laws_study.yaml", "--steps", "1e-3", "--out", str(tmp_path / "laws")])
    assert code == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("pneucosim: error: --out:") and "exists already; pass --overwrite" in line


EQUIVALENT = SCENARIOS / "laws_equivalent.yaml"


def char_poly(law, rho, D, lam):
    """The loop's characteristic polynomial in w = 1/z (coefficients, lowest power first), D = q + f.

    Plant:      (1 − w)·S = ρ·w·G·V,  G = f·w^(q+1) + (1 − f)·w^q   (the command applied over a step)
    Pending:    Pn = f·w^(q+1) + w + … + w^q                         (commands sent, not yet applied)
    Estimator:  (1 − (1 − λ)·w)·Ψ = λ·((1 − w)·S − w·G·V)             (one-step-delayed, low-passed)
    Law:        (1 + Pn)·V = −S − (D + 1)·Ψ   (implicit: Ψ = 0)
    Eliminating S and Ψ leaves X(w)·V = 0; X(0) = 1, so the loop is stable iff every root |w| > 1."""
    q = math.floor(D + 1e-9)
    f = D - q
    mono = lambda i: np.eye(i + 1)[i]  # noqa: E731  w^i
    G = P.polyadd(f * mono(q + 1), (1 - f) * mono(q))
    Pn = P.polyadd(f * mono(q + 1), sum((mono(i) for i in range(1, q + 1)), np.zeros(1)))
    one_w = np.array([1.0, -1.0])
    wG = P.polymul(mono(1), G)
    if law == "implicit":  # (1 − w)(1 + Pn) + ρ·w·G
        return P.polyadd(P.polymul(one_w, P.polyadd([1.0], Pn)), rho * wG)
    a = np.array([1.0, -(1.0 - lam)])
    # the law times a·(1 − w), with (1 − w)·S = ρ·wG·V and a·Ψ = λ·(ρ − 1)·wG·V:
    # a·(1 − w)·(1 + Pn)·V = −a·ρ·wG·V − (D + 1)·λ·(1 − w)·(ρ − 1)·wG·V
    lhs = P.polymul(P.polymul(a, one_w), P.polyadd([1.0], Pn))
    rhs = P.polyadd(-rho * P.polymul(a, wG), -(D + 1) * lam * P.polymul(one_w, (rho - 1.0) * wG))
    return P.polysub(lhs, rhs)


def stable(law, rho, D, lam):
    return bool(np.min(np.abs(P.polyroots(char_poly(law, rho, D, lam)))) > 1.0)


def band(law, D, lam):
    """(lo, hi) of the stable ρ from a scan and bisection on the polynomial."""
    rhos = np.linspace(0.005, 4.0, 400)
    ok = [r for r in rhos if stable(law, r, D, lam)]
    if not ok:
        return None

    def edge(inside, outside):
        for _ in range(40):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if stable(law, mid, D, lam) else (inside, mid)
        return inside
    step = rhos[1] - rhos[0]
    lo = ok[0] if ok[0] == rhos[0] else edge(ok[0], ok[0] - step)
    return lo, edge(ok[-1], ok[-1] + step)


def rho_range(M_nominal=30.0, t1=8.0):
    """ρ = (gain/M(ym))/(gain/M_nominal) along ÿm = −4·ym − 4·ẏm + 4·sin(πt/2) from rest (laws_study)."""
    sol = solve_ivp(lambda t, x: [x[1], -4 * x[0] - 4 * x[1] + 4 * math.sin(math.pi * t / 2)], (0, t1), [0, 0],
                    rtol=1e-10, atol=1e-12, dense_output=True)
    ym = sol.sol(np.linspace(0, t1, 80001))[0]
    p = cylinder.PAPER_CYLINDER
    rho = M_nominal / (p.M0 + p.M1 * np.abs(np.sin(ym)))
    return rho.min(), rho.max()


def test_the_polynomial_gives_the_bands_of_the_issue():
    """The hand-derived bands (docs/theory.md §13) from the transfer function, not the state matrix."""
    assert band("implicit", 0.0, 0.1)[1] == pytest.approx(2.0, abs=1e-6)
    assert band("equivalent", 1.0, 1.0) == pytest.approx((0.8, 1.25), abs=1e-6)
    lo, hi = band("equivalent", 1.0, 0.1)
    assert (round(lo, 2), round(hi, 2)) == (0.17, 1.83)


@pytest.mark.integration
@pytest.mark.parametrize("algorithm,tau_over_h", [("jacobi", 0.0), ("gauss-seidel", 0.5), ("jacobi", 0.5)])
def test_design_reports_the_laws_delay_rho_range_band_and_lambda(algorithm, tau_over_h):
    h = 1e-3
    (row,) = pneucosim.design(EQUIVALENT, [h], algorithms=[algorithm], dead_times=[tau_over_h * h])
    D = (1.0 if algorithm == "jacobi" else 0.0) + tau_over_h
    assert row["loop_delay_recommended"] == pytest.approx(D) and row["loop_delay"] == pytest.approx(D)
    lo, hi = rho_range()
    assert row["rho_range"] == pytest.approx((lo, hi), rel=1e-4)
    assert row["stable_band"] == pytest.approx(band("equivalent", D, row["estimator_gain"]), abs=1e-6)
    holds = [lam for lam in laws.LAMBDAS if (b := band("equivalent", D, lam)) and b[0] < lo and hi < b[1]]
    assert row["estimator_gain_recommended"] == max(holds)
    assert "warning" not in row


def _validate(*sets):
    args = [a for s in sets for a in ("--set", s)]
    return subprocess.run([sys.executable, "-m", "pneucosim.cli", "validate", str(EQUIVALENT), *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.integration
def test_validate_warns_in_one_line_when_rho_leaves_the_band_and_not_inside_it():
    inside = _validate()
    assert inside.returncode == 0 and inside.stderr == ""
    lo, hi = band("equivalent", 0.0, 0.1)
    rlo, rhi = rho_range(M_nominal=100.0)  # b̂ from the heaviest load: ρ up to 3.3
    assert rhi > hi  # the theory says this one leaves the band
    out = _validate("controller.M_nominal=100")
    assert out.returncode == 0, out.stderr
    (line,) = out.stderr.splitlines()
    assert line.startswith("pneucosim: warning: law equivalent: b/b_hat ranges over") and "chatter" in line
    assert f"[{rlo:.3g}, {rhi:.3g}]" in line and f"{hi:.3g}" in line
    with pytest.warns(UserWarning, match="b/b_hat ranges over"):
        pneucosim.validate(EQUIVALENT, set={"controller.M_nominal": 100})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pneucosim.validate(EQUIVALENT)


@pytest.mark.integration
def test_validate_says_in_one_line_when_the_run_is_too_long_to_analyse():
    """A start time of -1e30 s (found by the slow document fuzzer) gave numpy's 'Maximum allowed dimension
    exceeded' traceback from the laws' analysis; the plan stands and the analysis says why it cannot run."""
    out = _validate("master.start_time=-1e30")
    assert out.returncode == 0, out.stderr
    (line,) = out.stderr.splitlines()
    assert line == ("pneucosim: warning: the laws' analysis: the run from t = -1e+30 to 8 s holds 1e+33 steps of "
                    "h = 0.001 s; it samples at most 1e+08")


@pytest.mark.integration
@pytest.mark.parametrize("scenario_name,algorithm", [("laws_equivalent.yaml", "gauss-seidel"),
                                                     ("laws_equivalent.yaml", "jacobi"),
                                                     ("laws_unknown_load.yaml", "jacobi")])
def test_the_error_constant_predicts_the_equivalent_laws_error(scenario_name, algorithm):
    """max |e| ≈ C·h² from laws.predict_error within 3 % of co-simulation, for M(y) varying along the
    trajectory (ρ drifts: the term κ·ρ·h²·d(φ/ρ)/dt) and for the unknown load (ρ constant after 3 s)."""
    from pneucosim.config import scenario
    h = 1e-3
    values = {"master.step": h, "master.algorithm": algorithm, "controller.law": "equivalent"}
    s = scenario.with_values(scenario.read(SCENARIOS / scenario_name), values)
    D = 1.0 if algorithm == "jacobi" else 0.0
    predicted = laws.predict_error(s, h, D, s.metrics.transient)["predicted_max_abs_error"]
    measured = pneucosim.run(s, trace=False, plot=False).metrics["max_abs_error_after_transient"]
    assert measured == pytest.approx(predicted, rel=0.03)


@pytest.mark.integration
def test_design_prints_the_laws_advice_and_warning_below_its_table(capsys):
    from pneucosim.cli import main
    assert main(["design", str(EQUIVALENT), "--steps", "1e-3", "--algorithm", "jacobi", "--dead-times", "0",
                 "--set", "controller.M_nominal=100"]) == 0
    lines = capsys.readouterr().out.splitlines()
    lo, hi = band("equivalent", 1.0, 0.1)
    rlo, rhi = rho_range(M_nominal=100.0)
    (line,) = [x for x in lines if x.startswith("h = 0.001, jacobi, tau/h = 0: loop_delay 1 (recommended 1)")]
    assert f"rho = b/b_hat in [{rlo:.3g}, {rhi:.3g}], stable for {lo:.3g} < rho < {hi:.3g}" in line
    assert "; warning: law equivalent: b/b_hat ranges over" in line


@pytest.mark.parametrize("command", [["validate"], ["design", "--steps", "1e-3"], ["laws", "--steps", "1e-3"]])
def test_parameters_the_controller_refuses_are_one_line_before_any_analysis(command, tmp_path, capsys):
    """am1 = 0: the reference model's exact step divides by am1; the analysis came first and raised
    ZeroDivisionError (the slow fuzz found it, laws_equivalent.yaml). The controller's own check
    (smc.check, the rule its FMUs apply) now refuses it for every analysis, as the FMU would."""
    out = ["--out", str(tmp_path / "out")] if command[0] == "laws" else []
    code = cli.main([*command, str(SCENARIOS / "laws_equivalent.yaml"), "--set", "fmus.controller.parameters.am1=0",
                     "--quiet", *out])
    assert (code, capsys.readouterr().err) == (2, "pneucosim: error: fmus.controller.parameters: am1 must be > 0, "
                                                  "got 0.0\n")
    assert not (tmp_path / "out").exists()


def test_an_event_that_retunes_the_controller_to_refused_values_is_named():
    raw = {**yaml.safe_load((SCENARIOS / "laws_unknown_load.yaml").read_text()),
           "events": [{"time": 3.0, "set": {"plant.M0": 100}}, {"time": 5.0, "set": {"controller.delta": 0.0}}]}
    with pytest.raises(ScenarioError, match=r"^events\[1\] \(t = 5 s\): the controller's parameters: "
                                                      r"delta must be > 0, got 0\.0$"):
        pneucosim.validate(raw)
