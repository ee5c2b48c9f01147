"""`pneucosim laws`: the sampling-aware laws against the paper's law at its best, over h, couplings, dead times.

For every (h, algorithm, τ) the boundary layer's δ_min is measured (boundary.delta_min_observed: the
smallest δ that does not chatter, to 2 %; 'sat at δ_min' is the upper end of its bracket), then four
co-simulations of the scenario: law sat at δ_min and at 1.2·δ_min, law implicit and law equivalent
(their loop_delay filled in from the coupling and τ). Each row holds max |e| after the transient,
chattering (metrics.CHATTERING_RULE), TV(u)/s and max |S|, and their ratios to sat at δ_min (TV to sat at
1.2·δ_min). The fitted order of each law is the slope of log max |e| against log h (numerics.fit_order)
per algorithm and τ/h. The equivalent law's predicted error (laws.predict_error) stands beside it.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from ...cosim import runner
from ...config import scenario as scenario_mod
from ...errors import DivergenceError
from ...files import write_text
from . import boundary
from ..theory import laws
from ..theory.loop import loop
from ..theory.numerics import fit_order

VARIANTS = ("sat at δ_min", "sat at 1.2·δ_min", "implicit", "equivalent")
KEYS = ("max_abs_error_after_transient", "chattering", "tv_u_per_s", "max_abs_S", "s_burst_sign_changes",
        "s_burst_undamped")


def _metrics(s, values, fmu_dir):
    try:
        m = runner.run(scenario_mod.with_values(s, values), None, trace=False, plot=False, fmu_dir=fmu_dir).metrics
    except DivergenceError as exc:
        return {"chattering": True, "diverged": str(exc), **{k: float("nan") for k in KEYS if k != "chattering"}}
    return {k: m[k] for k in KEYS}


def cell(s, h, algorithm, tau, fmu_dir=None) -> list[dict]:
    """The four rows of one (h, algorithm, τ)."""
    lp = loop(s)
    ctl, plant = lp.controller_name, lp.plant_name
    started = time.perf_counter()
    b = boundary.delta_min_observed(s, h, algorithm, overrides=[f"{plant}.dead_time={tau!r}"], fmu_dir=fmu_dir)
    base = boundary.with_step(s, h, algorithm, [f"{plant}.dead_time={tau!r}"])
    runs = {"sat at δ_min": {f"{ctl}.law": "sat", f"{ctl}.delta": b.hi},
            "sat at 1.2·δ_min": {f"{ctl}.law": "sat", f"{ctl}.delta": 1.2 * b.hi},
            "implicit": {f"{ctl}.law": "implicit"}, "equivalent": {f"{ctl}.law": "equivalent"}}
    rows = [{"h": h, "algorithm": algorithm, "dead_time": tau, "law": name, "delta_min": b.hi,
             "delta": values.get(f"{ctl}.delta"), **_metrics(base, values, fmu_dir)} for name, values in runs.items()]
    ref, smooth = rows[0], rows[1]
    for r in rows:
        r["error_ratio"] = r["max_abs_error_after_transient"] / ref["max_abs_error_after_transient"]
        r["S_ratio"] = r["max_abs_S"] / ref["max_abs_S"]
        r["tv_ratio"] = r["tv_u_per_s"] / smooth["tv_u_per_s"]
    D = (1.0 if algorithm == "jacobi" else 0.0) + tau / h
    pred = laws.predict_error(scenario_mod.with_values(base, {f"{ctl}.law": "equivalent"}), h, D,
                              s.master.start_time + s.metrics.transient)
    rows[3].update(predicted_max_abs_error=pred["predicted_max_abs_error"], error_constant_C=pred["error_constant_C"])
    for r in rows:
        r["cell_time_s"] = time.perf_counter() - started
    return rows


def study(s, steps, algorithms, dead_times, fmu_dir=None, progress=False) -> list[dict]:
    """Every cell's four rows, by algorithm, h, τ; progress: a bar over the cells (progress.bar)."""
    from ...progress import bar
    cells = [(algorithm, h, tau) for algorithm in algorithms for h in steps for tau in dead_times(h)]
    rows = []
    with bar(len(cells), "cell", show=progress) as shown:
        for algorithm, h, tau in cells:
            rows += cell(s, h, algorithm, tau, fmu_dir)
            shown.update(1)
    return rows


def orders(rows) -> list[dict]:
    """The fitted order of max |e| against h per law, algorithm and τ/h (two steps or more)."""
    out = []
    groups = {}
    for r in rows:
        groups.setdefault((r["law"], r["algorithm"], round(r["dead_time"] / r["h"], 9)), []).append(r)
    for (law, algorithm, f), group in groups.items():
        if len({r["h"] for r in group}) > 1:
            group = sorted(group, key=lambda r: r["h"])
            order = fit_order([r["h"] for r in group], [r["max_abs_error_after_transient"] for r in group])
            out.append({"law": law, "algorithm": algorithm, "tau_over_h": f, "order": order})
    return out


def table(rows, fitted) -> list[str]:
    out = ["| h [s] | algorithm | τ/h | law | δ | max \\|e\\| | ratio | chattering | TV(u)/s | TV ratio | max \\|S\\| | ratio |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        delta = f"{r['delta']:.4g}" if r["delta"] is not None else "–"
        out.append(f"| {r['h']:.3g} | {r['algorithm']} | {r['dead_time'] / r['h']:.3g} | {r['law']} | {delta} | "
                   f"{r['max_abs_error_after_transient']:.3g} | {r['error_ratio']:.4f} | {r['chattering']} | "
                   f"{r['tv_u_per_s']:.4g} | {r['tv_ratio']:.3f} | {r['max_abs_S']:.3g} | {r['S_ratio']:.3f} |")
    pred = [r for r in rows if "predicted_max_abs_error" in r]
    if pred:
        out += ["", "Equivalent law, predicted max |e| = C·h² (docs/theory.md §13):", "",
                "| h [s] | algorithm | τ/h | predicted | measured | measured/predicted | C [mm/s²] |", "|---|---|---|---|---|---|---|"]
        out += [f"| {r['h']:.3g} | {r['algorithm']} | {r['dead_time'] / r['h']:.3g} | {r['predicted_max_abs_error']:.3g} | "
                f"{r['max_abs_error_after_transient']:.3g} | "
                f"{r['max_abs_error_after_transient'] / r['predicted_max_abs_error']:.3f} | {r['error_constant_C']:.4g} |"
                for r in pred]
    if fitted:
        out += ["", "| law | algorithm | τ/h | fitted order of max \\|e\\| in h |", "|---|---|---|---|"]
        out += [f"| {o['law']} | {o['algorithm']} | {o['tau_over_h']:.3g} | {o['order']:.3f} |" for o in fitted]
    return out


def figure(rows, path, title):
    """max |e| after the transient against h, one line per law (and per algorithm, τ/h)."""
    from ...figures import save, subplots
    fig, ax = subplots(figsize=(6.5, 4.6))
    styles = dict(zip(VARIANTS, ("C0", "C2", "C1", "C3")))
    groups = {}
    for r in rows:
        groups.setdefault((r["law"], r["algorithm"], round(r["dead_time"] / r["h"], 9)), []).append(r)
    for (law, algorithm, f), group in sorted(groups.items()):
        group = sorted(group, key=lambda r: r["h"])
        marker = ("o" if algorithm == "gauss-seidel" else "s") if f == 0 else ("^" if algorithm == "gauss-seidel" else "v")
        ax.loglog([r["h"] for r in group], [r["max_abs_error_after_transient"] for r in group], "-" + marker,
                  color=styles[law], mfc="none", lw=1, label=f"{law}, {algorithm}, τ = {f:g}h")
    ax.set_xlabel("communication step h [s]")
    ax.set_ylabel("max |e| after the transient [mm]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    return save(fig, path, dpi=120)


def write(rows, fitted, out: Path, title: str, command: str) -> None:
    out.mkdir(parents=True, exist_ok=True)
    figure(rows, out / "laws.png", title)
    write_text(out / "laws.json", json.dumps({"rows": rows, "orders": fitted}, indent=1) + "\n")
    write_text(out / "report.md", "\n".join([f"# {title}", "", f"Command: `{command}`", "",
                                             *table(rows, fitted)]) + "\n")
