"""The prediction-started boundary search (numerics.BracketSearch) against predicates with a known boundary."""
import math

import pytest

from pneucosim.analysis.theory.numerics import BracketSearch


def _search(true, guess=1.0, k=1, rel_tol=0.02):
    """Run a search on 'chatters below true'; (lo, hi, runs, rounds)."""
    search, rounds = BracketSearch(guess, rel_tol), 0
    while not search.done:
        for delta in search.propose(k):
            search.record(delta, delta < true)
        rounds += 1
    lo, hi = search.bracket()
    return lo, hi, len(search.results), rounds


@pytest.mark.parametrize("true", [0.3, 0.9, 0.97, 0.99, 1.0, 1.004, 1.012, 1.03, 1.5, 20.0])
@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_bracket_holds_the_boundary_to_the_tolerance(true, k):
    lo, hi, runs, _ = _search(true, k=k)
    assert lo < true <= hi and hi / lo <= 1.02


def test_a_good_prediction_needs_few_runs():
    # within ±1 % (one grid cell around the guess): 2 runs; within ±3 %: at most 4 (the old bisection: 8)
    for true in (0.991, 0.995, 1.0, 1.005, 1.0099):
        assert _search(true)[2] == 2
    for true in (0.971, 0.98, 0.985, 1.015, 1.02, 1.029):
        assert _search(true)[2] <= 4
    # hand check: the first two trials are guess·1.02^(±1/2), the pair of a 2 % cell
    search = BracketSearch(2.0)
    assert search.propose(2) == pytest.approx([2.0 / math.sqrt(1.02), 2.0 * math.sqrt(1.02)], rel=1e-8)


def test_more_trials_per_round_take_fewer_rounds():
    for true in (0.9, 1.5, 0.3):
        rounds = [_search(true, k=k)[3] for k in (1, 2, 4)]
        assert rounds[0] > rounds[1] >= rounds[2]


def test_widening_stops_beyond_reach():
    search = BracketSearch(1.0, reach=8.0)
    with pytest.raises(ValueError, match="still chattering"):
        while True:
            for delta in search.propose(1):
                search.record(delta, True)
    search = BracketSearch(1.0, reach=8.0)
    with pytest.raises(ValueError, match="no chattering even"):
        while True:
            for delta in search.propose(1):
                search.record(delta, False)


def test_a_non_monotone_trial_cannot_invert_the_bracket():
    search = BracketSearch(1.0)
    for delta, chatters in ((1.0, False), (0.95, True), (1.2, True), (0.9, False), (0.85, True)):
        search.record(delta, chatters)
    assert search.bracket() == (0.85, 0.9)  # the lowest quiet δ and the chattering one below it
