"""The observed chattering boundary: the smallest boundary layer δ that does not chatter, for a step h.

delta_min_observed runs the co-simulation (runner.run, no files) at each trial δ and
judges it with the metrics' chattering rule (metrics.CHATTERING_RULE); a run that diverges counts as
chattering. Without a bracket it starts from the time-varying model's prediction (theory.theory_for,
model=True: within 1.5 % of the observation) and searches around it (numerics.BracketSearch: 2-4
runs for a good prediction). With an explicit bracket [lo, hi] it widens that until it brackets the
boundary and bisects (numerics.bisect_boundary), as before. The study (study.py) drives the same
search over many (h, algorithm) pairs at once, on the sweeps' executors.
"""
from __future__ import annotations

from ...config import scenario as scenario_mod
from ...cosim import runner
from ...errors import DivergenceError, SimulationError
from ..theory.numerics import Boundary, BracketSearch, bisect_boundary
from ..theory.theory import theory_for


def with_step(s, h: float, algorithm: str | None = None, overrides=()):
    """A copy of a validated scenario with master.step = h (and the algorithm, further overrides).

    An output.interval below h is raised to h (it only decimates the trace).
    """
    values = {"master.step": h}
    if s.output.interval is not None and s.output.interval < h:
        values["output.interval"] = h
    if algorithm is not None:
        values["master.algorithm"] = algorithm
    values.update(scenario_mod.parse_override(item) for item in overrides)
    return scenario_mod.with_values(s, values)


def trial_metrics(s, delta: float, fmu_dir=None) -> dict:
    """Run the scenario with the controller's δ = delta; its metrics (a divergence counts as chattering)."""
    ref = s.metrics.boundary
    trial = scenario_mod.with_values(s, {".".join(ref): float(delta)})
    try:
        return runner.run(trial, None, trace=False, plot=False, fmu_dir=fmu_dir).metrics
    except DivergenceError as exc:
        return {"chattering": True, "diverged": str(exc)}


def _bracket(predicate, lo, hi, widen=2.0, tries=6):
    """Widen [lo, hi] geometrically until predicate(lo) and not predicate(hi)."""
    for _ in range(tries):
        if predicate(lo):
            break
        lo /= widen
    else:
        raise SimulationError(f"boundary: no chattering even at delta={lo:g}; the scenario may be too short "
                              f"or its metrics window too small to chatter (master.stop_time, metrics.transient)")
    for _ in range(tries):
        if not predicate(hi):
            break
        hi *= widen
    else:
        raise SimulationError(f"boundary: still chattering at delta={hi:g}; no chatter-free boundary layer found")
    return lo, hi


def delta_min_observed(s, h: float, algorithm: str | None = None, *, lo=None, hi=None, rel_tol=0.02,
                       overrides=(), fmu_dir=None, guess=None) -> Boundary:
    """The observed δ_min of scenario s at step h (and algorithm), by co-simulation, one run at a time.

    Without lo and hi: a search around `guess` (default: the time-varying model's δ_min for this h
    and coupling). With either: the bracket [lo, hi] (the missing end 0.5 or 1.1 x the frozen theory),
    widened until it brackets the boundary, then bisected.
    """
    trial = with_step(s, h, algorithm, overrides)
    cache = {}  # δ -> metrics of that run

    def predicate(delta):
        if delta not in cache:
            cache[delta] = trial_metrics(trial, delta, fmu_dir)
        return bool(cache[delta]["chattering"])

    if lo is None and hi is None:
        search = BracketSearch(guess or theory_for(trial, model=True)["delta_min_model"], rel_tol)
        while not search.done:
            for delta in search.propose(1):
                search.record(delta, predicate(delta))
        result = Boundary(*search.bracket(), len(cache))
    else:
        guess = theory_for(trial)["delta_min"]
        lo = 0.5 * guess if lo is None else lo
        hi = 1.1 * guess if hi is None else hi
        lo, hi = _bracket(predicate, lo, hi)
        result = bisect_boundary(predicate, lo, hi, rel_tol)
    trials = tuple((d, bool(m["chattering"])) for d, m in cache.items())
    return Boundary(result.lo, result.hi, len(cache), trials, above=cache[result.hi])
