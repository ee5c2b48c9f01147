"""`pneucosim design`: which boundary layer δ to use for a step h and a dead time τ, and what error it gives.

For every (h, τ, algorithm), without co-simulation (docs/theory.md §12):
    delta_min                 the time-varying model's δ_min (theory.delta_min_model), the boundary a
                              run of this scenario would observe (within 1.5 % in the studies)
    delta_min_frozen          the frozen-coefficient limit (the bound for a run that holds the worst instant)
    delta_recommended         margin·delta_min
    predicted_max_abs_error   max |e| after the transient of the model at delta_recommended
    predicted_max_abs_S       (law: sign) the sign law's quasi-sliding band, model (band.model_band)
verify co-simulates each recommendation (law sat at delta_recommended; for a sign-law scenario also the
scenario itself) and adds the measured values beside the predictions. Every row has a status: ok, or
failed with its one-line error (no boundary in the model, e.g. a window after the transient too short
for the chattering rule, or a failed verification run) and no numbers; Rows.failed lists those.
"""
from __future__ import annotations

import time

from ...config import scenario as scenario_mod
from ...cosim import runner
from ...errors import DivergenceError, ScenarioError, SimulationError, describe
from ...fmu_src import smc
from ..theory import band, laws, rig as rig_theory, theory
from ..theory.loop import RIG, loop, plant_model

KEYS = ("h", "algorithm", "dead_time", "delta_min", "delta_recommended", "predicted_max_abs_error")


class Rows(list):
    """design()'s rows (a list of dicts, as JSON prints them); failed: those with status failed."""

    @property
    def failed(self) -> list:
        return [r for r in self if r["status"] == "failed"]


def check_margin(margin: float) -> float:
    if not (isinstance(margin, (int, float)) and margin >= 1.0 and margin < float("inf")):
        raise ScenarioError(f"--margin {margin}: must be a number >= 1 (a margin below 1 recommends a "
                            "chattering δ)")
    return float(margin)


def variant(s, h, algorithm, values):
    """A copy of scenario s at step h with the algorithm and further dotted values set."""
    base = {"master.step": h, "master.algorithm": algorithm}
    if s.output.interval is not None and s.output.interval < h:
        base["output.interval"] = h
    return scenario_mod.with_values(s, {**base, **values})


def rig_point(s, h: float, algorithm: str, dead_time: float | None, margin: float) -> dict:
    """One row of a rig scenario: the rig theory's δ_min (the valve lag T_a included), the
    recommendation, and the static error it leaves at a hold (rig_theory.static_error); the rig has no
    model of the dynamic error (predicted_max_abs_error is nan)."""
    started = time.perf_counter()
    th = rig_theory.theory_for(s, h, algorithm, None if dead_time is None else float(dead_time))
    recommended = margin * th["delta_min"]
    return {"h": h, "algorithm": algorithm, "dead_time": th["dead_time"], "delta_min": th["delta_min"],
            "delta_min_frozen": th["delta_min"], "delta_recommended": recommended,
            "predicted_max_abs_error": float("nan"), "T_a": th["T_a"], "regime": th["regime"],
            "predicted_static_error": recommended * th["static_error_per_delta"],
            "design_time_s": time.perf_counter() - started}


def design_point(s, h: float, algorithm: str, dead_time: float | None, margin: float) -> dict:
    """One row: the model's δ_min, the recommendation and the predicted error (no co-simulation)."""
    if plant_model(s) == RIG:
        return rig_point(s, h, algorithm, dead_time, margin)
    lp = loop(s)
    tau = lp.dead_time if dead_time is None else float(dead_time)
    started = time.perf_counter()
    samples, window, _ = theory.scenario_samples(s, h)
    d_model = theory.delta_min_model(samples, h, algorithm, window, dead_time=tau)
    frozen, _ = theory.delta_min_from(samples, h, algorithm, window, tau)
    recommended = margin * d_model
    row = {"h": h, "algorithm": algorithm, "dead_time": tau, "delta_min": d_model, "delta_min_frozen": frozen,
           "delta_recommended": recommended,
           "predicted_max_abs_error": band.model_error(samples, recommended, h, algorithm, window, tau)}
    if any(p.controller.law == smc.LAW_SIGN for p in lp.pieces):
        sign = band.model_band(samples, h, algorithm, window, tau)
        row.update(predicted_max_abs_S=sign["max_abs_S"], predicted_max_abs_error_sign=sign["max_abs_error"],
                   simple_band_S=band.simple_band(samples, h, algorithm, window, tau))
    advice = laws.recommend(variant(s, h, algorithm, {f"{lp.plant_name}.dead_time": tau}))
    if advice:  # a sampling-aware law: what to predict over, the ρ range and the stable band
        row.update({k: v for k, v in advice.items() if k != "law"})
    row["design_time_s"] = time.perf_counter() - started
    return row


def _measure(s, fmu_dir):
    try:
        return runner.run(s, None, trace=False, plot=False, fmu_dir=fmu_dir).metrics
    except DivergenceError as exc:
        return {"chattering": True, "diverged": str(exc), "max_abs_error_after_transient": float("nan"),
                "max_abs_S": float("nan"), "wall_time_s": float("nan")}


def verify_point(s, row: dict, fmu_dir=None) -> dict:
    """Co-simulate the recommendation (law sat) and, for a sign-law scenario, the scenario as it is."""
    lp = loop(s, plant_model(s))
    ctl, plant = lp.controller_name, lp.plant_name
    values = {f"{plant}.dead_time": row["dead_time"]}
    m = _measure(variant(s, row["h"], row["algorithm"], {**values, f"{ctl}.law": "sat",
                                                          f"{ctl}.delta": row["delta_recommended"]}), fmu_dir)
    out = {"chattering": bool(m["chattering"]), "measured_max_abs_error": m["max_abs_error_after_transient"],
           "run_time_s": m.get("wall_time_s", float("nan"))}
    if "predicted_max_abs_S" in row:
        sign = _measure(variant(s, row["h"], row["algorithm"], values), fmu_dir)
        out.update(measured_max_abs_S=sign["max_abs_S"], measured_max_abs_error_sign=sign["max_abs_error_after_transient"])
    return {**row, **out}


def design(s, steps, algorithms, dead_times=None, margin=1.2, verify=False, fmu_dir=None,
           progress=False) -> list[dict]:
    """All rows, by algorithm, dead time, then h. dead_times: a function h -> [τ] or None (the scenario's).
    progress: a bar over the rows (progress.bar)."""
    from ...progress import bar
    margin = check_margin(margin)
    if s.metrics is None:
        raise ScenarioError("design: the scenario needs a metrics section (its transient sets the window)")
    cells = [(algorithm, h, tau) for algorithm in algorithms for h in steps
             for tau in (dead_times(h) if dead_times else [None])]
    rows = []
    with bar(len(cells), "row", show=progress) as shown:
        for algorithm, h, tau in cells:
            try:
                row = design_point(variant(s, h, algorithm, {}), h, algorithm, tau, margin)
                row = {**(verify_point(s, row, fmu_dir) if verify else row), "status": "ok", "error": None}
            except SimulationError as exc:  # this row fails, the others go on
                tau = loop(s, plant_model(s)).dead_time if tau is None else float(tau)
                row = {"h": h, "algorithm": algorithm, "dead_time": tau, "status": "failed", "error": describe(exc)}
            rows.append(row)
            shown.update(1)
    return Rows(sorted(rows, key=lambda r: (r["algorithm"], r["dead_time"] / r["h"], r["h"])))


def table(rows, units=None) -> list[str]:
    """A plain-text table of the rows (the CLI's output without --json); failed rows listed below it.
    units: {"delta", "e", "S"} -> unit, as the controller FMU declares them (default mm/s, mm, mm/s)."""
    u = {"delta": "mm/s", "e": "mm", "S": "mm/s", **(units or {})}
    failed = [f"failed: h = {r['h']:.3g}, {r['algorithm']}, tau/h = {r['dead_time'] / r['h']:.4g}: {r['error']}"
              for r in rows if r["status"] == "failed"]
    rows = [r for r in rows if r["status"] == "ok"]
    sign = any("predicted_max_abs_S" in r for r in rows)
    rig = any("predicted_static_error" in r for r in rows)
    verified = any("chattering" in r for r in rows)
    head = ["h [s]", "algorithm", "tau/h", f"delta_min [{u['delta']}]", f"delta_rec [{u['delta']}]",
            f"pred max|e| [{u['e']}]"]
    head += [f"pred max|S| (sign) [{u['S']}]", f"simple band [{u['S']}]"] if sign else []
    head += ["valve T_a [s]", f"static |e| [{u['e']}]"] if rig else []
    head += ["chatters", f"meas max|e| [{u['e']}]"] + ([f"meas max|S| (sign) [{u['S']}]"] if sign else []) if verified else []
    widths = [max(12, len(x)) for x in head]
    lines = ["  ".join(f"{x:>{w}s}" for x, w in zip(head, widths))]
    for r in rows:
        cells = [f"{r['h']:.3g}", r["algorithm"], f"{r['dead_time'] / r['h']:.4g}", f"{r['delta_min']:.5g}",
                 f"{r['delta_recommended']:.5g}", f"{r['predicted_max_abs_error']:.4g}"]
        if sign:
            cells += [f"{r['predicted_max_abs_S']:.4g}", f"{r['simple_band_S']:.4g}"]
        if rig:
            cells += [f"{r['T_a']:.4g}", f"{r['predicted_static_error']:.4g}"]
        if verified:
            cells += [str(r["chattering"]), f"{r['measured_max_abs_error']:.4g}"]
            cells += [f"{r['measured_max_abs_S']:.4g}"] if sign else []
        lines.append("  ".join(f"{x:>{w}s}" for x, w in zip(cells, widths)))
    return lines + [law_line(r) for r in rows if "loop_delay_recommended" in r] + failed


def law_line(r) -> str:
    """A sampling-aware law's advice for one row (laws.recommend), in one line; its warning when it has one."""
    band = r["stable_band"]
    lo = 0 if band is not None and band[0] <= 0.006 else (band or (0,))[0]  # the scan starts at 0.005
    where = "nowhere" if band is None else f"for {lo:.3g} < rho < {band[1]:.3g}"
    line = (f"h = {r['h']:.3g}, {r['algorithm']}, tau/h = {r['dead_time'] / r['h']:.4g}: loop_delay "
            f"{r['loop_delay']:g} (recommended {r['loop_delay_recommended']:g}), rho = b/b_hat in "
            f"[{r['rho_range'][0]:.3g}, {r['rho_range'][1]:.3g}], stable {where}")
    if "estimator_gain_recommended" in r:  # the equivalent law
        lam = r["estimator_gain_recommended"]
        line += f" at estimator_gain {r['estimator_gain']:g} (recommended {'none holds the range' if lam is None else lam})"
    return line + (f"; warning: {r['warning']}" if "warning" in r else "")
