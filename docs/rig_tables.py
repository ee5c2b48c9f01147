"""The tables of docs/rig.md that are not the valves study itself, measured by co-simulation:

    python docs/rig_tables.py changes   which changes reach the rig's reported errors (h = 1 ms, Gauss-Seidel)
    python docs/rig_tables.py laws      the sampling-aware laws on the rig against the layer law

`changes` measures δ_min and the errors at 1.1·δ_min (pneucosim.valves) of the baseline step
experiment and of variants: the fast valve, the surface slope c1, the scaling of u (κ), the friction.
`laws` runs the implicit and equivalent laws with the loop delay of the coupling, and with the valve's
equivalent lag T_a/h added to it, beside the layer law at 1.2·δ_min of the linear theory (design's
recommendation). Each prints a markdown table; native FMUs.
"""
import argparse
import json
from pathlib import Path

import pneucosim
from pneucosim import api
from pneucosim.analysis.studies import valves
from pneucosim.analysis.theory import rig as rig_theory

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


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", choices=("changes", "laws"))
    {"changes": changes, "laws": laws}[ap.parse_args().table]()
