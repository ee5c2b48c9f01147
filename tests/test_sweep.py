"""Sweep files: grid expansion, validation messages, the worker function, the heatmap."""
import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneucosim.config import yamlio
from pneucosim.errors import ScenarioError
from pneucosim.sweeps import executors
from pneucosim.sweeps import spec as sweep
from pneucosim.sweeps.heatmaps import heatmap

from support.paths import SCENARIOS

QUICKSTART = str(SCENARIOS / "quickstart.yaml")


def write_sweep(tmp_path, **content):
    """A sweep file in tmp_path over the shipped quickstart (unless base is given)."""
    content = {"base": QUICKSTART, "set": {"master.stop_time": 1, "metrics.transient": 0.5}, **content}
    path = tmp_path / "s.yaml"
    path.write_text(yamlio.dump(content))
    return path


# --- grid expansion ------------------------------------------------------------------------------

def test_list_axis_is_kept_as_given():
    assert sweep.axis_values(["gauss-seidel", "jacobi"], "grid.a") == ("gauss-seidel", "jacobi")
    assert sweep.axis_values([1, 2.5], "grid.a") == (1, 2.5)


def test_logspace_and_linspace():
    assert sweep.axis_values({"logspace": [-3, -1, 3]}, "g") == (0.001, 0.01, 0.1)
    assert sweep.axis_values({"linspace": [0, 1, 5]}, "g") == (0.0, 0.25, 0.5, 0.75, 1.0)
    assert sweep.axis_values({"logspace": [2, 2, 1]}, "g") == (100.0,)


@settings(max_examples=60, deadline=None)
@given(lo=st.floats(-8, 3), span=st.floats(0.01, 5), n=st.integers(2, 40),
       kind=st.sampled_from(["logspace", "linspace"]))
def test_spaced_axes_have_n_increasing_values_between_the_ends(lo, span, n, kind):
    values = sweep.axis_values({kind: [lo, lo + span, n]}, "g")
    ends = (10 ** lo, 10 ** (lo + span)) if kind == "logspace" else (lo, lo + span)
    assert len(values) == n and all(isinstance(x, float) for x in values)
    assert values[0] == pytest.approx(ends[0], rel=1e-11, abs=1e-300 if kind == "logspace" else 1e-11)
    assert values[-1] == pytest.approx(ends[1], rel=1e-11, abs=1e-11)
    assert all(b > a for a, b in zip(values, values[1:]))
    assert sweep.axis_values({kind: [lo, lo + span, n]}, "g") == values  # stable: same keys on resume


@settings(max_examples=40, deadline=None)
@given(sizes=st.lists(st.integers(1, 4), min_size=1, max_size=3))
def test_points_are_the_product_in_file_order_last_key_fastest(tmp_path_factory, sizes):
    grid = {f"controller.p{i}": list(range(10 * i, 10 * i + n)) for i, n in enumerate(sizes)}
    s = sweep.parse({"base": QUICKSTART, "grid": grid}, tmp_path_factory.mktemp("g") / "s.yaml")
    points = s.points()
    assert len(points) == math.prod(sizes)
    assert [tuple(p.values()) for p in points] == list(itertools.product(*grid.values()))
    assert all(list(p) == list(grid) for p in points)


def test_scenario_raw_sets_every_grid_value(tmp_path):
    s = sweep.read(write_sweep(tmp_path, grid={"master.step": [1e-3], "controller.delta": [5]}))
    raw = s.scenario_raw(s.points()[0])
    assert raw["master"]["step"] == 1e-3 and raw["master"]["stop_time"] == 1
    assert raw["fmus"]["controller"]["parameters"]["delta"] == 5
    assert s.definition()["grid"] == [["master.step", [1e-3]], ["controller.delta", [5]]]


# --- validation ----------------------------------------------------------------------------------

@pytest.mark.parametrize("content,message", [
    ({"grid": {"controller.delta": [1]}, "base": None}, r"base: expected a string"),
    ({"grid": {"controller.delta": [1]}, "gird": 1}, r"sweep\.gird: unknown key \(did you mean 'grid'\?\)"),
    ({"grid": {"controller.delta": [1]}, "base": "missing.yaml"}, r"missing\.yaml: cannot read"),
    ({"grid": {"controller.delta": [1]}, "set": {"colour.x": 1}}, r"set\.colour\.x: 'colour' is neither a section"),
    ({"grid": {}}, r"grid: give at least one key"),
    ({"grid": [1, 2]}, r"grid: expected a mapping, got a list"),
    ({"grid": {"controller.delta": []}}, r"grid\.controller\.delta: an empty list gives no points"),
    ({"grid": {"controller.delta": 5}}, r"grid\.controller\.delta: expected a list of values, \{logspace"),
    ({"grid": {"controller.delta": {"range": [1, 2, 3]}}}, r"grid\.controller\.delta: expected a list"),
    ({"grid": {"controller.delta": {"logspace": [1, 2]}}},
     r"grid\.controller\.delta\.logspace: expected \[lo_exp, hi_exp, n\]"),
    ({"grid": {"controller.delta": {"linspace": [1, 2, 0]}}}, r"linspace\[2\]: n must be an integer >= 1, got 0"),
    ({"grid": {"controller.delta": {"linspace": [1, "a", 3]}}}, r"linspace\[1\]: expected a number"),
    ({"grid": {"controller.delta": {"logspace": [1, 400, 3]}}}, r"logspace: the values overflow"),
    ({"grid": {"controller.delta": [1, 2, 1]}}, r"grid\.controller\.delta: the value 1 appears more than once"),
    ({"grid": {"master.stop_time": [1, 2]}}, r"grid\.master\.stop_time: is also in set"),
    ({"grid": {"controller.delta": [1]}, "metric": "error"},
     r"metric: 'error' is not allowed.*; allowed: max_abs_error,"),
    ({"grid": {"controller.delta": [1]}, "heatmap": {"x": "master.step", "y": "controller.delta"}},
     r"heatmap\.x: 'master\.step' is not allowed.*; allowed: controller\.delta$"),
    ({"grid": {"controller.delta": [1], "master.step": [1e-3]},
      "heatmap": {"x": "master.step", "y": "master.step"}},
     r"heatmap\.y: must differ from heatmap\.x"),
    ({"grid": {"controller.delta": [1], "master.algorithm": ["jacobi"]},
      "heatmap": {"x": "master.algorithm", "y": "controller.delta"}},
     r"heatmap\.x: grid\.master\.algorithm must hold numbers"),
])
def test_sweep_file_errors_name_the_key_path(tmp_path, content, message):
    path = write_sweep(tmp_path, **content)
    with pytest.raises(ScenarioError, match=message) as info:
        sweep.read(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_base_is_required(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("grid: {controller.delta: [1]}\n")
    with pytest.raises(ScenarioError, match=r"sweep\.base: required key is missing"):
        sweep.read(path)


def test_heatmap_defaults_to_step_and_delta_when_both_are_swept(tmp_path):
    both = sweep.read(write_sweep(tmp_path, grid={"controller.delta": [1], "master.step": [1e-3]}))
    assert both.heatmap == ("master.step", "controller.delta") and both.metric == sweep.DEFAULT_METRIC
    assert sweep.read(write_sweep(tmp_path, grid={"controller.delta": [1]})).heatmap is None
    off = sweep.read(write_sweep(tmp_path, grid={"controller.delta": [1], "master.step": [1e-3]}, heatmap=None))
    assert off.heatmap is None


@pytest.mark.parametrize("grid,message", [
    ({"master.step": [1e-3, -1]}, r"grid\.master\.step = -1: master\.step: must be > 0"),
    ({"master.stepp": [1e-3]}, r"grid\.master\.stepp = 0\.001: master\.stepp: unknown key \(did you mean 'step'\?\)"),
    ({"controller.delta": [1], "master.start_time": [0, 0.6]},
     r"grid\.master\.start_time = 0\.6: metrics\.transient: must end before stop_time"),
    ({"master.step": [-1], "master.algorithm": ["gauss"]},
     r"grid point master\.step=-1, master\.algorithm='gauss': master\.algorithm: 'gauss' is not allowed"),
])
def test_a_grid_value_that_does_not_apply_is_named(tmp_path, grid, message):
    s = sweep.read(write_sweep(tmp_path, grid=grid))
    with pytest.raises(ScenarioError, match=message) as info:
        sweep.check(s)
    assert "\n" not in str(info.value)


@pytest.mark.integration
@pytest.mark.parametrize("grid,message", [
    ({"controller.deltaa": [1.0]}, r"grid\.controller\.deltaa = 1\.0: fmus\.controller\.parameters\.deltaa"),
    ({"controller.delta": [1.0], "controller.law": ["sat", "bogus"]},
     r"grid\.controller\.law = 'bogus': fmus\.controller\.parameters\.law: 'bogus' is not allowed"),
])
def test_grid_values_are_checked_against_the_fmus(tmp_path, grid, message):
    s = sweep.read(write_sweep(tmp_path, grid=grid))
    with pytest.raises(ScenarioError, match=message):
        sweep.check(s)


@pytest.mark.integration
@pytest.mark.parametrize("name,count", [("sweep_quick.yaml", 24), ("sweep_headline.yaml", 220)])
def test_shipped_sweeps_check(name, count):
    s = sweep.read(SCENARIOS / name)
    points = sweep.check(s)
    assert len(points) == count and s.description and s.heatmap == ("master.step", "controller.delta")
    assert "master.algorithm" in s.keys and len({p.raw["master"]["algorithm"] for p in points}) == 2


@pytest.mark.integration
def test_run_point_reports_a_failing_point_as_data(tmp_path, fmu_dir):
    s = sweep.read(write_sweep(tmp_path, grid={"controller.delta": [0, 25]}))
    bad, good = (executors.run_point(p.raw, str(s.base_dir), str(fmu_dir)) for p in sweep.check(s))
    assert bad["status"] == "failed" and "delta must be > 0" in bad["error"] and bad["metrics"] is None
    assert good["status"] == "ok" and good["error"] is None and good["metrics"]["steps"] == 1000
    assert good["point_wall_time_s"] > 0


# --- heatmap -------------------------------------------------------------------------------------

def test_heatmap_draws_a_png_with_a_boundary_line(tmp_path):
    hs, deltas = [1e-4, 1e-3, 1e-2], [0.1, 1.0, 10.0, 100.0]
    cells = [(h, d, "ok", h / d) for h in hs for d in deltas if (h, d) != (1e-2, 0.1)]
    cells.append((1e-2, 0.1, "failed", None))
    calls = []
    out = heatmap(hs, deltas, cells, tmp_path / "map.png", x_label="h", y_label="δ", metric="m",
                  boundary=lambda h: calls.append(h) or 7000 * h, boundary_label="theory")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and calls == hs
    cells = [(h, 1.0, "diverged" if h > 1e-3 else "ok", h < 1e-3) for h in hs]
    heatmap(hs, [1.0], cells, tmp_path / "b.png", x_label="h", y_label="δ", metric="chattering")
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"
