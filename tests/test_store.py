"""The SQLite result store: exactly-once rows, resume, refusal to overwrite, rows never torn."""
import csv
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from pneucosim.cli import main
from pneucosim.config import yamlio
from pneucosim.errors import ScenarioError
from pneucosim.sweeps.store import Store, canonical

from support.paths import SCENARIOS

DEFINITION = {"base": {"master": {"step": 0.001}}, "grid": [["controller.delta", [1, 2]], ["master.algorithm", ["a"]]]}
KEYS = ["controller.delta", "master.algorithm"]


@pytest.fixture
def store(tmp_path):
    with Store.create(tmp_path / "sweep.db", DEFINITION, KEYS) as s:
        yield s


def test_rows_round_trip_and_export_to_csv(store, tmp_path):
    store.write(1, {"controller.delta": 2, "master.algorithm": "a"}, "failed", "boom", None, 0.5)
    store.write(0, {"controller.delta": 1, "master.algorithm": "a"}, "ok", None, {"steps": 10, "e": 0.25}, 1.5)
    rows = store.rows()
    assert [r["idx"] for r in rows] == [0, 1] and rows[0]["metrics"] == {"steps": 10, "e": 0.25}
    assert rows[1] == {"idx": 1, "point": {"controller.delta": 2, "master.algorithm": "a"}, "status": "failed",
                       "error": "boom", "metrics": {}, "point_wall_time_s": 0.5}
    assert store.counts() == {"ok": 1, "failed": 1, "diverged": 0}
    assert store.done() == {canonical({"master.algorithm": "a", "controller.delta": d}) for d in (1, 2)}
    with open(store.export_csv(tmp_path / "sweep.csv")) as fh:
        table = list(csv.DictReader(fh))
    assert list(table[0]) == ["idx", *KEYS, "status", "error", "point_wall_time_s", "steps", "e"]
    assert table[0]["controller.delta"] == "1" and table[0]["e"] == "0.25" and table[1]["error"] == "boom"
    columns = [r[1] for r in store.conn.execute("PRAGMA table_info(points)")]
    assert KEYS[0] in columns and store.conn.execute(
        'SELECT json_extract(metrics, "$.e") FROM points WHERE "controller.delta" = 1').fetchone() == (0.25,)


def test_a_point_is_stored_exactly_once(store):
    point = {"controller.delta": 1, "master.algorithm": "a"}
    store.write(0, point, "ok", None, {}, 1.0)
    with pytest.raises(sqlite3.IntegrityError):
        store.write(0, dict(reversed(point.items())), "ok", None, {}, 1.0)  # same point, other key order
    assert store.conn.execute("SELECT COUNT(*) FROM points").fetchone() == (1,)
    with pytest.raises(ValueError, match="status"):
        store.write(1, {"controller.delta": 2, "master.algorithm": "a"}, "done", None, {}, 1.0)


def test_the_store_is_in_wal_mode_with_the_definition_in_meta(store):
    assert store.conn.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    assert json.loads(store.meta("definition")) == DEFINITION and store.grid_keys == KEYS


def test_an_existing_store_is_never_overwritten(store):
    with pytest.raises(ScenarioError, match="already exists here; pass --resume .* or --out another folder"):
        Store.create(store.path, DEFINITION, KEYS)


def test_resume_needs_the_same_definition(store):
    store.write(0, {"controller.delta": 1, "master.algorithm": "a"}, "ok", None, {}, 1.0)
    other = {**DEFINITION, "grid": [["controller.delta", [1, 3]], ["master.algorithm", ["a"]]]}
    with pytest.raises(ScenarioError, match=r"holds a different sweep \(changed: grid\)"):
        Store.open(store.path, other)
    with Store.open(store.path, json.loads(json.dumps(DEFINITION))) as again:
        assert len(again.done()) == 1


def test_open_refuses_what_is_not_a_store(tmp_path):
    with pytest.raises(ScenarioError, match="no sweep store to resume"):
        Store.open(tmp_path / "none.db", DEFINITION)
    (tmp_path / "junk.db").write_text("not sqlite")
    with pytest.raises(ScenarioError, match="not a pneucosim sweep store"):
        Store.open(tmp_path / "junk.db", DEFINITION)
    with pytest.raises(ScenarioError, match="grid.status: the name of a store column"):
        Store.create(tmp_path / "x.db", DEFINITION, ["status"])


# --- the command: interrupt, kill -9, resume -----------------------------------------------------

DELTAS = [20, 25, 30, 35, 40, 45, 50, 55]


def _sweep_file(tmp_path, deltas=DELTAS):
    path = tmp_path / "kill.yaml"
    path.write_text(yamlio.dump({"base": str(SCENARIOS / "quickstart.yaml"),
                                 "set": {"master.stop_time": 1, "metrics.transient": 0.5, "master.step": 1e-4},
                                 "grid": {"controller.delta": deltas}}))
    return path


def _rows(db):
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
            return conn.execute("SELECT COUNT(*) FROM points").fetchone()[0]
    except sqlite3.OperationalError:  # tables not created yet
        return 0


def _start(path, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "pneucosim.cli", "sweep", str(path), "--out", str(out),
                             "--workers", "1", "--quiet", *extra], stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=os.environ.copy())


def _wait_rows(proc, db, n, timeout=60):
    deadline = time.monotonic() + timeout
    while _rows(db) < n:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "no rows appeared"
        time.sleep(0.05)


def _live_group(pgid):
    """Pids of the process group that are running (not zombies), by ps."""
    out = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(pgid)], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.split() and not line.split()[1].startswith("Z")]


def _reap(proc):
    """Kill what is left of the sweep's own process group (orphaned workers) and wait."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


@pytest.mark.integration
def test_interrupt_and_kill_lose_no_finished_point_and_resume_completes(tmp_path, fmu_dir, capsys):
    path, out = _sweep_file(tmp_path), tmp_path / "out"
    db = out / "sweep.db"
    proc = _start(path, out)  # Ctrl-C: exit 130, one line, sweep.csv written with the finished rows
    try:
        _wait_rows(proc, db, 1)
        os.kill(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=30) == 130
        err = proc.stderr.read().strip().splitlines()
        assert len(err) == 1 and "interrupted" in err[0] and "--resume" in err[0], err
    finally:
        _reap(proc)
    with open(out / "sweep.csv") as fh:
        assert len(list(csv.DictReader(fh))) == _rows(db) < len(DELTAS)
    proc = _start(path, out, "--resume")  # kill -9 of the writer in the middle of the sweep
    try:
        _wait_rows(proc, db, _rows(db) + 1)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10
        while _live_group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _live_group(proc.pid), "the workers outlived their killed parent"
    finally:
        _reap(proc)
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        before = set(conn.execute("SELECT point, finished_at, metrics FROM points"))
    assert 0 < len(before) < len(DELTAS)
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    with sqlite3.connect(db) as conn:  # the rows stored before the kill are kept as they were
        assert before <= set(conn.execute("SELECT point, finished_at, metrics FROM points"))
    with Store.open(db, _definition(path)) as store:
        rows = store.rows()
    assert sorted(r["point"]["controller.delta"] for r in rows) == DELTAS  # every point once
    assert all(r["status"] == "ok" and r["metrics"]["steps"] == 10000 for r in rows)
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--resume"]) == 0  # nothing left to run
    assert "8 points (8 ok, 0 failed, 0 diverged), 0 run" in capsys.readouterr().out


def _definition(path):
    from pneucosim.sweeps import spec as sweep
    return sweep.read(path).definition()


def _one_line(capsys, *fragments):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(f in err[0] for f in fragments) and "Traceback" not in err[0], err


@pytest.mark.integration
def test_the_command_refuses_to_overwrite_or_mix_sweeps(tmp_path, fmu_dir, capsys):
    path, out = _sweep_file(tmp_path, [25]), tmp_path / "out"
    out.mkdir()
    Store.create(out / "sweep.db", _definition(path), ["controller.delta"]).close()
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    _one_line(capsys, "pneucosim: error:", "sweep.db: a sweep store already exists", "--resume")
    _sweep_file(tmp_path, [25, 30])
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 2
    _one_line(capsys, "holds a different sweep (changed: grid)")
    assert main(["sweep", str(path), "--out", str(tmp_path / "new"), "--workers", "0", "--quiet"]) == 2
    _one_line(capsys, "--workers: must be >= 1")
    assert not (tmp_path / "new").exists()  # options are checked before anything is written


@pytest.mark.integration
def test_resume_refuses_results_of_a_changed_model(tmp_path, fmu_dir, capsys, monkeypatch):
    """A sweep resumed after fmu_src changed would mix two models' results: refused, one line."""
    from pneucosim.builtin import build as fmus
    path, out = _sweep_file(tmp_path, [25]), tmp_path / "out"
    out.mkdir()
    Store.create(out / "sweep.db", _definition(path), ["controller.delta"]).close()
    real = fmus.source_hash
    monkeypatch.setattr(fmus, "source_hash", lambda model: "changed" if model.name == "PneumaticCylinder"
                        else real(model))
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--quiet"]) == 2
    _one_line(capsys, "holds a different sweep (changed: models)")
