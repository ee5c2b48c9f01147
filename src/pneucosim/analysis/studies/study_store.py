"""The boundary study's store: one SQLite database in the study folder, written as results arrive.

    meta(key PRIMARY KEY, value)              the study definition (canonical JSON), creation time
    theory(pair PRIMARY KEY, result)          theory.theory_for(..., model=True) of each pair (JSON)
    trials(pair, delta, chattering, metrics, wall_time_s, finished_at; PRIMARY KEY (pair, delta))
    pairs(pair PRIMARY KEY, status, error, row, finished_at)   a finished pair: its row (JSON) or error

`pair` is the canonical JSON of the pair's keys ({"algorithm": ..., "h": ...}; a study may add
keys), as sweeps/store.py keys its points. Only the parent process writes, one transaction per
result, in WAL mode with synchronous FULL, so a study killed at any moment keeps every result it
had received; `pneucosim boundary ... --resume` reopens the store (same definition only) and runs
neither a finished pair nor a stored trial again.
"""
from __future__ import annotations

import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

from ...errors import ScenarioError
from ...sweeps.store import canonical, open_meta

SCHEMA_VERSION = "1"
STATUSES = ("ok", "failed")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class StudyStore:
    """An open study database: StudyStore.create or StudyStore.open; close() when done (or `with`)."""

    def __init__(self, path: Path, conn: sqlite3.Connection):
        self.path, self.conn = Path(path), conn

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(path, isolation_level=None)
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        return conn

    @classmethod
    def create(cls, path: Path, definition: dict) -> "StudyStore":
        path = Path(path)
        if path.exists():
            raise ScenarioError(f"{path}: a boundary store already exists here; pass --resume to continue it")
        conn = cls._connect(path)
        with conn:
            conn.execute("BEGIN")
            conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            conn.execute("CREATE TABLE theory (pair TEXT PRIMARY KEY, result TEXT NOT NULL)")
            conn.execute("CREATE TABLE trials (pair TEXT NOT NULL, delta REAL NOT NULL, chattering INTEGER "
                         "NOT NULL, metrics TEXT, wall_time_s REAL, finished_at TEXT NOT NULL, "
                         "PRIMARY KEY (pair, delta))")
            statuses = ", ".join(f"'{s}'" for s in STATUSES)
            conn.execute(f"CREATE TABLE pairs (pair TEXT PRIMARY KEY, status TEXT NOT NULL CHECK (status IN "
                         f"({statuses})), error TEXT, row TEXT, finished_at TEXT NOT NULL)")
            conn.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("schema_version", SCHEMA_VERSION), ("definition", canonical(definition)), ("created", _now())])
        return cls(path, conn)

    @classmethod
    def open(cls, path: Path, definition: dict) -> "StudyStore":
        """An existing store, which must hold the same definition (else ScenarioError)."""
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(f"--resume: {path} does not exist; there is no boundary study to resume")
        conn, meta, stored = open_meta(cls._connect, path, "boundary")
        if meta.get("schema_version") != SCHEMA_VERSION or canonical(stored) != canonical(definition):
            parts = sorted(k for k in set(stored) | set(definition) if stored.get(k) != definition.get(k))
            conn.close()
            raise ScenarioError(f"{path}: holds a different study (changed: {', '.join(parts) or 'format'}); "
                                f"--resume needs the same scenario, set, tolerance and models (FMU sources)")
        return cls(path, conn)

    def _insert(self, sql: str, values) -> None:
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            self.conn.execute(sql, values)

    def write_theory(self, pair: dict, result: dict) -> None:
        self._insert("INSERT INTO theory VALUES (?, ?)", (canonical(pair), json.dumps(result)))

    def write_trial(self, pair: dict, delta: float, chattering: bool, metrics: dict, wall_time_s: float) -> None:
        self._insert("INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?)",
                     (canonical(pair), float(delta), int(bool(chattering)), json.dumps(metrics), wall_time_s, _now()))

    def write_pair(self, pair: dict, status: str, error: str | None, row: dict | None) -> None:
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        self._insert("INSERT INTO pairs VALUES (?, ?, ?, ?, ?)",
                     (canonical(pair), status, error, None if row is None else json.dumps(row), _now()))

    def theory(self) -> dict:
        """pair key (canonical JSON) -> stored theory result."""
        return {p: json.loads(r) for p, r in self.conn.execute("SELECT pair, result FROM theory")}

    def trials(self) -> dict:
        """pair key -> [(δ, chattering, metrics, wall_time_s)] in the order they were stored."""
        out = {}
        for pair, delta, chattering, metrics, wall in self.conn.execute(
                "SELECT pair, delta, chattering, metrics, wall_time_s FROM trials ORDER BY rowid"):
            out.setdefault(pair, []).append((delta, bool(chattering), json.loads(metrics), wall))
        return out

    def pairs(self) -> dict:
        """pair key -> (status, error, row) of every finished pair."""
        return {p: (s, e, json.loads(r) if r else None)
                for p, s, e, r in self.conn.execute("SELECT pair, status, error, row FROM pairs")}

    def close(self) -> None:
        self.conn.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
