"""The communication grid: integer steps, exact end, event index."""
from hypothesis import given
from hypothesis import strategies as st

from pneucosim.cosim.grid import Grid


def test_15_seconds_at_1ms_ends_exactly_at_stop():
    g = Grid(0.0, 15.0, 1e-3)
    assert g.n == 15000 and g.time(g.n) == 15.0 and g.index_at_or_after(3.0) == 3000


def test_non_multiple_ends_with_one_shorter_step():
    g = Grid(0.0, 1.0, 0.3)
    assert g.n == 4 and [g.time(k) for k in range(5)] == [0.0, 0.3, 0.6, 0.8999999999999999, 1.0]
    assert g.step(0) == 0.3 and abs(g.step(3) - 0.1) < 1e-15


@given(start=st.floats(-10, 10), span=st.floats(1e-3, 100), h=st.floats(1e-5, 1.0))
def test_grid_properties(start, span, h):
    g = Grid(start, start + span, h)
    assert g.time(g.n) == start + span
    assert all(g.time(k) < g.time(k + 1) for k in (0, g.n - 1))
    assert 0 < g.step(g.n - 1) <= h * (1 + 1e-6)
    last = g.time(g.n - 1)
    assert start + span - last > 1e-7 * h or g.n == 1
    k = g.index_at_or_after(start + span / 2)
    assert g.time(k) >= start + span / 2 - 1e-6 * h and (k == 0 or g.time(k - 1) < start + span / 2)
