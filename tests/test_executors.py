"""Executors: the local spawn pool and Dask, each running a tiny sweep with a failing point."""
import csv
import os
import sys
import time

import pytest

from pneucosim.cli import main
from pneucosim.config import yamlio
from pneucosim.errors import ScenarioError
from pneucosim.sweeps import executors
from pneucosim.sweeps.store import Store

from support.paths import SCENARIOS


def test_the_local_pool_runs_in_spawned_processes():
    pool = executors.LocalPool(2)
    try:
        futures = [pool.submit(os.getpid) for _ in range(4)]
        pids = {f.result() for f in pool.as_completed(futures)}
    finally:
        pool.close()
    assert pool.context.get_start_method() == "spawn" and os.getpid() not in pids and 1 <= len(pids) <= 2


def test_cancel_stops_running_points_at_once():
    pool = executors.LocalPool(1)
    future = pool.submit(time.sleep, 60)
    while not future.running():
        time.sleep(0.01)
    processes = pool.processes()
    started = time.monotonic()
    pool.close(cancel=True)
    while any(p.is_alive() for p in processes) and time.monotonic() - started < 10:
        time.sleep(0.05)  # the pool's own thread may be the one that reaps the worker
    assert time.monotonic() - started < 10 and not any(p.is_alive() for p in processes)


def _point():
    from pneucosim.sweeps import spec
    point = spec.check(spec.read(SCENARIOS / "sweep_quick.yaml"))[0]
    return executors.run_point, point.raw, str(SCENARIOS), None


@pytest.mark.integration
def test_workers_remove_their_extracted_fmus_when_closed_and_when_cancelled(tmp_path, monkeypatch):
    """A worker leaves without the interpreter's teardown (executors._leave) but after removing the
    FMUs it extracted: after a normal shut-down and after a cancel that terminates a running point."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the spawned workers extract below it
    fn, *args = _point()
    pool = executors.LocalPool(1)
    assert pool.submit(fn, *args).result()["status"] == "ok"
    started = time.monotonic()
    pool.close()
    assert time.monotonic() - started < 2.0
    assert not list(tmp_path.glob("pneucosim-fmu-*"))
    pool = executors.LocalPool(1)
    pool.submit(fn, *args).result()
    long = dict(args[0], master=dict(args[0]["master"], stop_time=1000.0))
    future = pool.submit(fn, long, *args[1:])
    while not future.running():
        time.sleep(0.01)
    time.sleep(0.5)  # inside the run
    processes = pool.processes()
    started = time.monotonic()
    pool.close(cancel=True)
    while any(p.is_alive() for p in processes) and time.monotonic() - started < 10:
        time.sleep(0.05)  # the pool's own thread may be the one that reaps the worker
    assert processes and not any(p.is_alive() for p in processes)
    assert not list(tmp_path.glob("pneucosim-fmu-*"))


def test_options_are_checked(monkeypatch):
    with pytest.raises(ScenarioError, match="--workers: must be >= 1, got 0"):
        executors.make(None, 0, 3)
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if Dask were not installed
    with pytest.raises(ScenarioError, match=r"^--scheduler: Dask is not installed; pip install -e '\.\[cluster\]'$"):
        executors.make("local", 2, 3)


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    """delta 0 makes the controller's do_step fail: 2 failed points and 2 ok ones."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.yaml"
    path.write_text(yamlio.dump({
        "base": str(SCENARIOS / "quickstart.yaml"), "set": {"master.stop_time": 0.5, "metrics.transient": 0.25},
        "grid": {"master.step": [1e-3], "controller.delta": [0, 25], "master.algorithm": ["gauss-seidel", "jacobi"]}}))
    return path


def _check_tiny(out):
    from pneucosim.sweeps import spec as sweep
    with Store.open(out / "sweep.db", sweep.read(out.parent / "tiny.yaml").definition()) as store:
        rows = store.rows()
    assert [r["status"] for r in rows] == ["failed", "failed", "ok", "ok"]
    assert all("fmi2DoStep" in r["error"] and "delta must be > 0" in r["error"] for r in rows[:2])
    assert all(r["metrics"]["steps"] == 500 and r["error"] is None for r in rows[2:])
    with open(out / "sweep.csv") as fh:
        assert [r["status"] for r in csv.DictReader(fh)] == ["failed", "failed", "ok", "ok"]
    assert {p.name for p in out.glob("heatmap_*.png")} == {
        "heatmap_max_abs_error_after_transient_gauss-seidel.png", "heatmap_max_abs_error_after_transient_jacobi.png"}
    return {r["point"]["master.algorithm"]: {k: v for k, v in r["metrics"].items() if k != "wall_time_s"}
            for r in rows[2:]}


@pytest.fixture(scope="module")
def pool_metrics(tiny_sweep, fmu_dir):
    out = tiny_sweep.parent / "pool"
    assert main(["sweep", str(tiny_sweep), "--out", str(out), "--workers", "2", "--quiet",
                 "--fmu-dir", str(fmu_dir)]) == 1  # 2 points failed (issue 17: exit 1, the store kept)
    return _check_tiny(out)


@pytest.mark.integration
def test_the_local_pool_records_a_failing_point_and_goes_on(pool_metrics):
    assert pool_metrics["jacobi"] != pool_metrics["gauss-seidel"]


@pytest.mark.integration
def test_a_dask_local_cluster_gives_the_same_results(tiny_sweep, fmu_dir, pool_metrics, capsys):
    pytest.importorskip("distributed")
    out = tiny_sweep.parent / "dask"
    assert main(["sweep", str(tiny_sweep), "--out", str(out), "--scheduler", "local", "--workers", "2",
                 "--fmu-dir", str(fmu_dir)]) == 1
    assert "4 points (2 ok, 2 failed, 0 diverged), 4 run" in capsys.readouterr().out
    assert _check_tiny(out) == pool_metrics


@pytest.mark.integration
def test_missing_dask_exits_2_with_one_line(tiny_sweep, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(["sweep", str(tiny_sweep), "--out", str(tmp_path / "o"), "--scheduler", "local", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["pneucosim: error: --scheduler: Dask is not installed; pip install -e '.[cluster]'"]
    assert not (tmp_path / "o").exists()


@pytest.mark.integration
def test_a_running_dask_cluster_is_used_by_address(tiny_sweep, fmu_dir, pool_metrics):
    distributed = pytest.importorskip("distributed")
    import logging
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                                  silence_logs=logging.ERROR) as cluster:
        out = tiny_sweep.parent / "remote"
        assert main(["sweep", str(tiny_sweep), "--out", str(out), "--scheduler", cluster.scheduler_address,
                     "--quiet", "--fmu-dir", str(fmu_dir)]) == 1
    assert _check_tiny(out) == pool_metrics
