"""The tables of docs/rig.md that are not the valves study itself, measured by co-simulation:

    python docs/rig_tables.py changes   which changes reach the rig's reported errors (h = 1 ms, Gauss-Seidel)
    python docs/rig_tables.py laws      the sampling-aware laws on the rig against the layer law
    python docs/rig_tables.py friction  the linear δ_min with the friction's describing function added
    python docs/rig_tables.py theory    the theory's δ_min (and each limit beside) against the study's measurement

`changes` measures δ_min and the errors at 1.1·δ_min (pneucosim.valves) of the baseline step
experiment and of variants: the fast valve, the surface slope c1, the scaling of u (κ), the friction.
`laws` runs the implicit and equivalent laws with the loop delay of the coupling, and with the valve's
equivalent lag T_a/h added to it, beside the layer law at 1.2·δ_min of the linear theory (design's
recommendation). `friction` adds to the sliding regime's linearisation (analysis/theory/rig.py) the
equivalent damping of LuGre's steady Coulomb and Stribeck force (its describing function, from
fmu_src/rig.lugre at the bristles' steady state) for a cycle at the layer's edge, |S| = δ at the
critical mode's frequency, and gives δ_min with and without it (no co-simulation). `theory` reads the
measured δ_min of rig-study/valves.csv (pneucosim valves) and sets beside it rig_theory.theory_for's
δ_min, its binding limit and the three limits it combines (no co-simulation). Each prints a markdown
table; native FMUs.
"""
import argparse
import json
import math
from pathlib import Path

import numpy as np

import pneucosim
from pneucosim import api
from pneucosim.analysis.studies import valves
from pneucosim.analysis.theory import rig as rig_theory
from pneucosim.analysis.theory import theory
from pneucosim.analysis.theory.loop import RIG, loop

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "scenarios" / "rig_step_baseline.yaml"
FAST = ROOT / "scenarios" / "rig_step_fast.yaml"
CHANGES = (  # label, scenario, --set values
    ("baseline (paper constants)", BASE, {}),
    ("fast valve", FAST, {}),
    ("fast valve, c1 = 6", FAST, {"controller.c1": 6}),
    ("fast valve, c1 = 14", FAST, {"controller.c1": 14}),
    ("baseline, u scaled x2 (kappa = 0.02718)", BASE, {"plant.kappa": 0.02718}),
    ("baseline, friction halved", BASE, {"plant.F_s": 15.586, "plant.F_c": 12.469}),
    ("fast valve, c1 = 14, friction halved", FAST, {"controller.c1": 14, "plant.F_s": 15.586, "plant.F_c": 12.469}),
)


def changes(h=1e-3):
    print("| change | δ_min [mm/s] | max \\|e\\| [mm] | static \\|e\\| forward, back [mm] |")
    print("|---|---|---|---|")
    for label, path, values in CHANGES:
        (row,) = pneucosim.valves([path], [h], algorithms=("gauss-seidel",), set=values, workers=1)
        if row["status"] != "ok":
            print(f"| {label} | failed: {row['error']} | | |")
            continue
        static = ", ".join(f"{x:.3g}" for x in json.loads(row["static_errors"]))
        print(f"| {label} | {row['delta_min_observed']:.4g} | {row['max_abs_error']:.3g} | {static} |")


def _run(values):
    r = pneucosim.run(BASE, set=values)
    e, t = r.trace["controller.e"], r.trace["time"]
    return r.metrics, valves.hold_errors(api.load(BASE, values), t, e)


def laws():
    print("| h [s] | coupling | law | loop_delay [steps] | chatters | max \\|e\\| [mm] | static \\|e\\| fwd, back [mm] |")
    print("|---|---|---|---|---|---|---|")
    for h in (1e-4, 1e-3):
        for algorithm in ("gauss-seidel", "jacobi"):
            common = {"master.step": h, "master.algorithm": algorithm}
            th = rig_theory.theory_for(api.load(BASE, common))
            D = 1.0 if algorithm == "jacobi" else 0.0
            cells = [("sat", "", {"controller.delta": 1.2 * th["delta_min"]})]
            for law in ("implicit", "equivalent"):
                cells += [(law, f"{D:g}", {"controller.law": law}),
                          (law, f"{D + th['T_a'] / h:.3g}", {"controller.law": law, "controller.loop_delay": D + th["T_a"] / h})]
            for law, delay, values in cells:
                m, static = _run({**common, **values})
                print(f"| {h:g} | {algorithm} | {law} | {delay or '-'} | {m['chattering']} | "
                      f"{m['max_abs_error_after_transient']:.3g} | {', '.join(f'{x:.3g}' for x in static)} |")


def _stable_with_friction(lin, p, c1, h, D, delta):
    """Whether the sampled loop with the friction's damping at |S| = δ is stable (a fixed point on ω)."""
    omega = 2.0 * math.pi * 10.0
    for _ in range(6):
        V = delta / (1000.0 * math.hypot(1.0, c1 / omega))  # m/s: |S| = 1000·|jω + c1|·|x| = δ
        A = lin.A.copy()
        A[1, 1] -= rig_theory.friction_damping(p, V) / p.M0
        lam = np.linalg.eigvals(rig_theory.SampledLoop(rig_theory.Linear(A, lin.B, lin.C, lin.bK, lin.K), h, D)
                                .step_map(delta))
        lam = lam[np.abs(lam - 1.0) > 1e-9]
        i = int(np.argmax(np.abs(lam)))
        if abs(np.angle(lam[i])) < 1e-9:
            break
        omega = abs(np.angle(lam[i])) / h
    return abs(lam[i]) < 1.0


def friction():
    print("| valve | h [s] | coupling | δ_min linear [mm/s] | with the friction's describing function | change |")
    print("|---|---|---|---|---|---|")
    for name in ("rig_step_fast", "rig_step_baseline", "rig_step_slow"):
        s = api.load(ROOT / "scenarios" / f"{name}.yaml")
        for h in (1e-5, 1e-3, 1e-2):
            for algorithm in ("gauss-seidel", "jacobi"):
                th = rig_theory.theory_for(s, h, algorithm)
                lp = loop(s, RIG)
                _, ym, piece, K = rig_theory.worst_instant(lp, th["window"], min(h, 1e-3))
                lin = rig_theory.linearise(piece.plant, piece.controller, ym, "sliding", lp.x0[0], K)
                D = theory.delay_of(theory.coupling_of(algorithm), h, 0.0)
                linear = th["delta_min_sliding"]  # the sliding loop's, which this table adds the friction to
                hi, lo = linear * 1.5, linear / 1.5
                while hi / lo > 1.001:  # bisection between a stable and an unstable δ
                    mid = math.sqrt(hi * lo)
                    hi, lo = (mid, lo) if _stable_with_friction(lin, piece.plant, piece.controller.c1, h, D, mid) \
                        else (hi, mid)
                print(f"| {name.removeprefix('rig_step_')} | {h:g} | {algorithm} | {linear:.5g} | {hi:.5g} | "
                      f"{hi / linear - 1:+.2%} |")


def theory_table(path=ROOT / "docs" / "rig-study" / "valves.csv"):
    import csv
    print("| valve | h [s] | coupling | measured [mm/s] | theory [mm/s] | theory/measured | binds | "
          "sliding | sticking | cycle |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    within = 0
    rows = [r for r in csv.DictReader(path.open()) if r["status"] == "ok"]
    for r in rows:
        th = rig_theory.theory_for(api.load(ROOT / "scenarios" / f"{r['valve']}.yaml"), float(r["h"]), r["algorithm"])
        obs = float(r["delta_min_observed"])
        within += abs(th["delta_min"] / obs - 1.0) <= 0.15
        print(f"| {r['valve'].removeprefix('rig_step_')} | {float(r['h']):g} | {r['algorithm']} | {obs:.4g} | "
              f"{th['delta_min']:.4g} | {th['delta_min'] / obs:.3f} | {th['regime']} | "
              + " | ".join(f"{th[k] / obs:.3f}" for k in ("delta_min_sliding", "delta_min_sticking", "delta_min_cycle"))
              + " |")
    print(f"\nwithin 15 %: {within} of {len(rows)} cells (the last three columns: each limit / measured)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", choices=("changes", "laws", "friction", "theory"))
    {"changes": changes, "laws": laws, "friction": friction, "theory": theory_table}[ap.parse_args().table]()
