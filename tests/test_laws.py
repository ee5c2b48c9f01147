"""The sampling-aware laws' theory (analysis/laws.py) against hand calculations and the laws themselves;
the `pneucosim laws` study on a short case."""
import json
import math

import numpy as np
import pytest

from pneucosim import cli
from pneucosim.analysis import laws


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
