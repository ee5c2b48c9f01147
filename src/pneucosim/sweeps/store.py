"""The sweep result store: one SQLite database per sweep folder, one row per grid point.

    meta(key PRIMARY KEY, value)      the sweep definition (canonical JSON), grid keys, creation time
    points(point PRIMARY KEY, idx, <one column per grid key>, status, error, metrics,
           point_wall_time_s, finished_at)

`point` is the canonical JSON of the point's grid values (sorted keys), so a point can be stored
only once. Only the parent process writes, one transaction per row, in WAL mode with synchronous
FULL: a row is either entirely in the database or not at all, whenever the writer is killed.
`metrics` is a JSON object (query it with json_extract; its wall_time_s is the co-simulation loop's);
point_wall_time_s is the whole point in its worker (parse, load the FMUs, run, free). Grid values that
are not numbers, strings or booleans are stored as JSON text.
"""
from __future__ import annotations

import csv
import json
import sqlite3
from datetime import datetime, timezone
from pathlib import Path

from ..errors import ScenarioError
from ..files import atomic_write

STATUSES = ("ok", "failed", "diverged")
SCHEMA_VERSION = "1"
FIXED = ("point", "idx", "status", "error", "metrics", "point_wall_time_s", "finished_at")


def canonical(data) -> str:
    """Canonical JSON: sorted keys, no spaces; equal data gives equal text."""
    try:
        return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    except TypeError:  # keys of mixed types ({1: a, "b": c}) do not sort: compare them as JSON does, as text
        return json.dumps(_text_keys(data), sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def _text_keys(data):
    if isinstance(data, dict):
        return {json.dumps(k) if not isinstance(k, str) else k: _text_keys(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_text_keys(v) for v in data]
    return data


def quote(name: str) -> str:
    """An SQL identifier for any column name (grid keys contain dots)."""
    return '"' + name.replace('"', '""') + '"'


def open_meta(connect, path: Path, what: str):
    """(connection, meta mapping, stored definition) of an existing store (sweep or boundary study);
    ScenarioError naming the file when it is not one."""
    conn = None
    try:
        conn = connect(path)
        meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
        return conn, meta, json.loads(meta["definition"])
    except (sqlite3.DatabaseError, KeyError, TypeError, ValueError) as exc:
        if conn is not None:
            conn.close()
        raise ScenarioError(f"{path}: not a pneucosim {what} store ({exc})") from None


def _cell(value):
    return value if value is None or isinstance(value, (int, float, str)) else canonical(value)


class Store:
    """An open sweep database. Use Store.create or Store.open; close() when done (or `with`)."""

    def __init__(self, path: Path, conn: sqlite3.Connection):
        self.path, self.conn = Path(path), conn
        self.grid_keys = json.loads(self.meta("grid_keys"))

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(path, isolation_level=None)  # autocommit; transactions are explicit
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        return conn

    @classmethod
    def create(cls, path: Path, definition: dict, grid_keys: list[str]) -> "Store":
        """A new database for a sweep definition; ScenarioError if the file exists."""
        path = Path(path)
        if path.exists():
            raise ScenarioError(f"{path}: a sweep store already exists here; pass --resume to continue "
                                f"it, or --out another folder")
        clash = [k for k in grid_keys if k in FIXED]
        if clash:
            raise ScenarioError(f"grid.{clash[0]}: the name of a store column; give the key as a longer path")
        conn = cls._connect(path)
        columns = ", ".join(f"{quote(k)}" for k in grid_keys)
        statuses = ", ".join(f"'{s}'" for s in STATUSES)
        with conn:
            conn.execute("BEGIN")
            conn.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            conn.execute(f"CREATE TABLE points (point TEXT PRIMARY KEY, idx INTEGER NOT NULL, "
                         f"{columns + ', ' if columns else ''}status TEXT NOT NULL CHECK (status IN "
                         f"({statuses})), error TEXT, metrics TEXT, point_wall_time_s REAL, "
                         f"finished_at TEXT NOT NULL)")
            conn.executemany("INSERT INTO meta VALUES (?, ?)", [
                ("schema_version", SCHEMA_VERSION), ("definition", canonical(definition)),
                ("grid_keys", json.dumps(list(grid_keys))),
                ("created", datetime.now(timezone.utc).isoformat(timespec="seconds"))])
        return cls(path, conn)

    @classmethod
    def open(cls, path: Path, definition: dict) -> "Store":
        """An existing database, which must hold the same sweep definition (else ScenarioError)."""
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(f"{path}: no sweep store to resume")
        conn, meta, stored = open_meta(cls._connect, path, "sweep")
        if meta.get("schema_version") != SCHEMA_VERSION:
            conn.close()
            raise ScenarioError(f"{path}: a store of format {meta.get('schema_version')!r}; this pneucosim "
                                f"reads format {SCHEMA_VERSION!r}: run the sweep into another --out")
        if canonical(stored) != canonical(definition):
            parts = sorted(k for k in set(stored) | set(definition) if stored.get(k) != definition.get(k))
            conn.close()
            raise ScenarioError(f"{path}: holds a different sweep (changed: {', '.join(parts)}); --resume "
                                f"needs the same base scenario, set, grid and models (FMU sources), "
                                f"or use another --out")
        return cls(path, conn)

    def meta(self, key: str) -> str | None:
        row = self.conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return row[0] if row else None

    def done(self) -> set[str]:
        """The point keys already stored (any status)."""
        return {row[0] for row in self.conn.execute("SELECT point FROM points")}

    def write(self, idx: int, point: dict, status: str, error: str | None, metrics: dict | None,
              point_wall_time_s: float | None) -> None:
        """Store one point in its own transaction; a point already stored is an IntegrityError."""
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {status!r}")
        names = ["point", "idx", *self.grid_keys, *FIXED[2:]]
        values = [canonical(point), idx, *(_cell(point[k]) for k in self.grid_keys), status, error,
                  None if metrics is None else json.dumps(metrics, separators=(",", ":")), point_wall_time_s,
                  datetime.now(timezone.utc).isoformat(timespec="milliseconds")]
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            self.conn.execute(f"INSERT INTO points ({', '.join(map(quote, names))}) "
                              f"VALUES ({', '.join('?' * len(names))})", values)

    def rows(self) -> list[dict]:
        """Every stored point in grid order: the grid values (as given), status, error, metrics, time."""
        out = []
        query = "SELECT point, idx, status, error, metrics, point_wall_time_s FROM points ORDER BY idx"
        for point, idx, status, error, metrics, wall in self.conn.execute(query):
            out.append({"idx": idx, "point": json.loads(point), "status": status, "error": error,
                        "metrics": json.loads(metrics) if metrics else {}, "point_wall_time_s": wall})
        return out

    def counts(self) -> dict:
        """Number of stored points by status."""
        found = dict(self.conn.execute("SELECT status, COUNT(*) FROM points GROUP BY status").fetchall())
        return {s: found.get(s, 0) for s in STATUSES}

    def export_csv(self, path: Path) -> Path:
        """Write every row to CSV: idx, grid keys, status, error, point_wall_time_s, then each metric."""
        rows = self.rows()
        metric_names = list(dict.fromkeys(name for row in rows for name in row["metrics"]))
        header = ["idx", *self.grid_keys, "status", "error", "point_wall_time_s", *metric_names]
        with atomic_write(path, newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for row in rows:
                writer.writerow([row["idx"], *(_cell(row["point"][k]) for k in self.grid_keys), row["status"],
                                 row["error"] or "", row["point_wall_time_s"],
                                 *(row["metrics"].get(name, "") for name in metric_names)])
        return Path(path)

    def close(self) -> None:
        self.conn.close()

    def discard(self) -> None:
        """Close and delete the database files (for a store this invocation created and left empty)."""
        self.close()
        for suffix in ("", "-wal", "-shm"):
            Path(f"{self.path}{suffix}").unlink(missing_ok=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
