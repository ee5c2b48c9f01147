"""The boundary study's driver and store: failed pairs, k-ary rounds, kill -9 and --resume."""
import csv
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from pneucosim import api
from pneucosim.analysis.studies import study
from pneucosim.analysis.studies.study_store import StudyStore
from pneucosim.cli import main
from pneucosim.errors import ScenarioError
from pneucosim.sweeps import executors

from support.paths import SCENARIOS

BOUNDARY = str(SCENARIOS / "boundary_paper.yaml")


def true_boundary(pair):
    return 6000.0 * pair["h"] * (2.0 if pair["algorithm"] == "jacobi" else 1.0)


@pytest.fixture
def fake_tasks(monkeypatch):
    """Tasks without co-simulation: the model predicts 1.5 % low; h = 3e-4 fails in its trials."""
    calls = []

    def theory_task(raw, base_dir, pair):
        return {"theory": {"delta_min": 1.1 * true_boundary(pair), "delta_min_model": 0.985 * true_boundary(pair),
                           "dead_time": 0.0},
                "error": None, "wall_time_s": 0.0}

    def trial_task(raw, base_dir, fmu_dir, pair, delta):
        calls.append((pair["h"], pair["algorithm"], delta))
        if pair["h"] == 3e-4:
            return {"metrics": None, "error": "controller: fmi2DoStep failed", "wall_time_s": 0.0}
        chatters = delta < true_boundary(pair)
        return {"metrics": {"chattering": chatters, "max_abs_error_after_transient": delta / 1e4,
                            "rms_error_after_transient": delta / 2e4}, "error": None, "wall_time_s": 0.0}
    monkeypatch.setattr(study, "theory_task", theory_task)
    monkeypatch.setattr(study, "trial_task", trial_task)
    return calls


def test_a_failed_pair_is_reported_and_the_others_are_kept(fake_tasks, fmu_dir, tmp_path):
    out = tmp_path / "b"
    result = api.boundary(BOUNDARY, [1e-4, 3e-4, 1e-3], out=out, workers=1, fmu_dir=fmu_dir)
    ok = [r for r in result.rows if r["status"] == "ok"]
    failed = [r for r in result.rows if r["status"] == "failed"]
    assert len(ok) == 4 and len(failed) == 2 and all(r["h"] == 3e-4 for r in failed)
    for r in ok:
        truth = true_boundary(r)
        assert r["delta_lo"] < truth <= r["delta_hi"] <= 1.02 * r["delta_lo"] and r["runs"] <= 4
    assert all("fmi2DoStep failed" in r["error"] for r in failed)
    report = (out / "report.md").read_text()
    assert "Failed pairs (2" in report and "h = 0.0003, jacobi: h=0.0003 jacobi: controller: fmi2DoStep failed" in report
    with StudyStore.open(out / "boundary.db", study.definition(api.load(BOUNDARY))) as store:
        assert sorted(s for s, _, _ in store.pairs().values()) == ["failed"] * 2 + ["ok"] * 4


class Wide(executors.Inline):
    workers = 4


def test_several_trials_of_one_pair_run_at_once_when_workers_are_free(fake_tasks, fmu_dir, monkeypatch):
    monkeypatch.setattr(executors, "make", lambda *a, **k: Wide())
    (row,) = study.run_study(api.load(BOUNDARY), [1e-4], ("gauss-seidel",), fmu_dir=fmu_dir)
    assert row["runs"] == 4  # one round of 4: the grid points nearest the prediction
    assert row["delta_lo"] < true_boundary(row) <= row["delta_hi"]


def test_resume_replays_stored_trials_without_running_them(fake_tasks, fmu_dir, tmp_path):
    out = tmp_path / "b"
    api.boundary(BOUNDARY, [1e-4, 1e-3], algorithms=("gauss-seidel",), out=out, workers=1, fmu_dir=fmu_dir)
    with sqlite3.connect(out / "boundary.db") as conn:  # forget one finished pair: its trials stay
        conn.execute("DELETE FROM pairs WHERE pair LIKE '%0.001%'")
    fake_tasks.clear()
    result = api.boundary(BOUNDARY, [1e-4, 1e-3], algorithms=("gauss-seidel",), out=out, resume=True,
                          workers=1, fmu_dir=fmu_dir)
    assert fake_tasks == [] and [r["status"] for r in result.rows] == ["ok", "ok"]


def test_resume_needs_the_same_study_and_an_existing_folder_is_refused(fake_tasks, fmu_dir, tmp_path):
    out = tmp_path / "b"
    api.boundary(BOUNDARY, [1e-3], algorithms=("gauss-seidel",), out=out, workers=1, fmu_dir=fmu_dir)
    with pytest.raises(ScenarioError, match="exists already"):
        api.boundary(BOUNDARY, [1e-3], out=out, workers=1, fmu_dir=fmu_dir)
    with pytest.raises(ScenarioError, match="holds a different study"):
        api.boundary(BOUNDARY, [1e-3], out=out, resume=True, set={"controller.c1": 20.0}, fmu_dir=fmu_dir)
    with pytest.raises(ScenarioError, match="no boundary study to resume"):
        api.boundary(BOUNDARY, [1e-3], out=tmp_path / "none", resume=True, fmu_dir=fmu_dir)


def _count(db, table):
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
            return conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


@pytest.mark.integration
def test_kill_9_keeps_finished_pairs_and_resume_completes_without_redoing_them(tmp_path, fmu_dir):
    out, db = tmp_path / "b", tmp_path / "b" / "boundary.db"
    args = ["boundary", BOUNDARY, "--steps", "1e-4,5e-5,2e-5", "--algorithm", "gauss-seidel",
            "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "pneucosim.cli", *args], stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=os.environ.copy())
    try:
        deadline = time.monotonic() + 120
        while _count(db, "pairs") < 1:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no pair finished"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        pairs = set(conn.execute("SELECT pair, finished_at, row FROM pairs"))
        trials = set(conn.execute("SELECT pair, delta, finished_at FROM trials"))
    assert 1 <= len(pairs) < 3
    assert main([*args, "--resume"]) == 0  # a trial run twice would break the trials' primary key
    with sqlite3.connect(db) as conn:
        assert pairs <= set(conn.execute("SELECT pair, finished_at, row FROM pairs"))
        assert trials <= set(conn.execute("SELECT pair, delta, finished_at FROM trials"))
        assert conn.execute("SELECT COUNT(*) FROM pairs WHERE status = 'ok'").fetchone()[0] == 3
    rows = list(csv.DictReader(open(out / "boundary.csv")))
    assert len(rows) == 3 and all(math.isclose(float(r["ratio_model"]), 1.0, abs_tol=0.03) for r in rows)
