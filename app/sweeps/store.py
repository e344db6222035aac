"""The sweep store: one SQLite file (``<data_dir>/sweeps.sqlite``). Every
finished run is committed the moment it arrives, keyed by (sweep_id,
run_index), so a crash loses no finished run and a resumed sweep re-queues
only runs that are not done.

Run states: ``pending`` (queued or on a worker), ``done``, ``failed``.
Sweep states: ``running``, ``done``, ``cancelled``, ``error``.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from app.sweeps.spec import SweepSpec
from app.sweeps.task import RunTask

SCHEMA = """
CREATE TABLE IF NOT EXISTS sweeps (
    id TEXT PRIMARY KEY, created REAL NOT NULL, spec TEXT NOT NULL, state TEXT NOT NULL,
    backend TEXT NOT NULL, error TEXT, finished REAL, token TEXT
);
CREATE TABLE IF NOT EXISTS runs (
    sweep_id TEXT NOT NULL REFERENCES sweeps(id), run_index INTEGER NOT NULL,
    vals TEXT NOT NULL, seed INTEGER NOT NULL, state TEXT NOT NULL DEFAULT 'pending',
    attempts INTEGER NOT NULL DEFAULT 0, dispatches INTEGER NOT NULL DEFAULT 0,
    error TEXT, final TEXT, series TEXT, wall_s REAL, worker TEXT, finished REAL,
    PRIMARY KEY (sweep_id, run_index)
);
"""

ACTIVE = ("running",)


class SweepStore:
    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")  # a committed run survives a crash of the process or the OS
        self._db.executescript(SCHEMA)
        columns = {r[1] for r in self._db.execute("PRAGMA table_info(sweeps)")}
        if "token" not in columns:  # a store from before tokens: its sweeps are the admin's to cancel
            self._db.execute("ALTER TABLE sweeps ADD COLUMN token TEXT")

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _exec(self, sql: str, args: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
        with self._lock:
            return self._db.execute(sql, args).fetchall()

    # -- sweeps ---------------------------------------------------------
    def create(self, sweep_id: str, spec: SweepSpec, backend: str, token_digest: str | None = None) -> None:
        rows = [(sweep_id, t.index, json.dumps(t.values), t.seed) for t in spec.tasks(sweep_id)]
        with self._lock:
            self._db.execute("BEGIN")
            self._db.execute("INSERT INTO sweeps (id, created, spec, state, backend, token) "
                             "VALUES (?, ?, ?, 'running', ?, ?)",
                             (sweep_id, time.time(), spec.model_dump_json(), backend, token_digest))
            self._db.executemany("INSERT INTO runs (sweep_id, run_index, vals, seed) VALUES (?, ?, ?, ?)", rows)
            self._db.execute("COMMIT")

    def exists(self, sweep_id: str) -> bool:
        return bool(self._exec("SELECT 1 FROM sweeps WHERE id = ?", (sweep_id,)))

    def spec(self, sweep_id: str) -> SweepSpec:
        (text,), = self._exec("SELECT spec FROM sweeps WHERE id = ?", (sweep_id,))
        return SweepSpec.model_validate_json(text)

    def token_digest(self, sweep_id: str) -> str | None:
        """The digest of the token that controls the sweep (app/live/access.py), None for an old sweep."""
        (digest,), = self._exec("SELECT token FROM sweeps WHERE id = ?", (sweep_id,))
        return str(digest) if digest else None

    def ids(self, states: tuple[str, ...] | None = None) -> list[str]:
        if states is None:
            return [r[0] for r in self._exec("SELECT id FROM sweeps ORDER BY created")]
        marks = ",".join("?" * len(states))
        return [r[0] for r in self._exec(f"SELECT id FROM sweeps WHERE state IN ({marks}) ORDER BY created", states)]

    def set_state(self, sweep_id: str, state: str, error: str | None = None) -> None:
        finished = None if state in ACTIVE else time.time()
        self._exec("UPDATE sweeps SET state = ?, error = ?, finished = ? WHERE id = ?",
                   (state, error, finished, sweep_id))

    def summary(self, sweep_id: str) -> dict[str, Any]:
        (created, state, backend, error, finished), = self._exec(
            "SELECT created, state, backend, error, finished FROM sweeps WHERE id = ?", (sweep_id,))
        counts = dict(self._exec("SELECT state, COUNT(*) FROM runs WHERE sweep_id = ? GROUP BY state", (sweep_id,)))
        return {"created": created, "state": state, "backend": backend, "error": error, "finished": finished,
                "done": counts.get("done", 0), "failed": counts.get("failed", 0),
                "pending": counts.get("pending", 0), "total": sum(counts.values())}

    # -- runs -----------------------------------------------------------
    def unfinished(self, sweep_id: str) -> list[RunTask]:
        """The runs still to do, with their worker deaths so far; done and failed runs never come back."""
        spec = self.spec(sweep_id)
        left = dict(self._exec("SELECT run_index, attempts FROM runs WHERE sweep_id = ? AND state = 'pending'",
                               (sweep_id,)))
        return [replace(t, attempts=left[t.index]) for t in spec.tasks(sweep_id) if t.index in left]

    def dispatched(self, task: RunTask) -> None:
        self._exec("UPDATE runs SET dispatches = dispatches + 1 WHERE sweep_id = ? AND run_index = ?",
                   (task.sweep_id, task.index))

    def finish(self, task: RunTask, result: dict[str, Any]) -> bool:
        """Commit a finished run; False if it was already finished (never overwritten)."""
        with self._lock:
            cur = self._db.execute(
                "UPDATE runs SET state = 'done', final = ?, series = ?, wall_s = ?, worker = ?, finished = ?, "
                "error = NULL "
                "WHERE sweep_id = ? AND run_index = ? AND state = 'pending'",
                (json.dumps(result["final"]), json.dumps(result["series"]), result.get("wall_s"),
                 result.get("worker"), time.time(), task.sweep_id, task.index))
            return cur.rowcount == 1

    def retry(self, task: RunTask, error: str) -> None:
        """A worker died under the run: count it and leave it pending."""
        self._exec("UPDATE runs SET attempts = attempts + 1, error = ? WHERE sweep_id = ? AND run_index = ? "
                   "AND state = 'pending'", (error, task.sweep_id, task.index))

    def fail(self, task: RunTask, error: str, attempts: int) -> None:
        self._exec("UPDATE runs SET state = 'failed', error = ?, attempts = ?, finished = ? "
                   "WHERE sweep_id = ? AND run_index = ? AND state = 'pending'",
                   (error, attempts, time.time(), task.sweep_id, task.index))

    def runs(self, sweep_id: str, series: bool = False) -> list[dict[str, Any]]:
        cols = "run_index, vals, seed, state, attempts, dispatches, error, final, wall_s, worker, finished"
        rows = self._exec(f"SELECT {cols}{', series' if series else ''} FROM runs WHERE sweep_id = ? "
                          "ORDER BY run_index", (sweep_id,))
        out = []
        for r in rows:
            rec = {"index": r[0], "values": json.loads(r[1]), "seed": r[2], "state": r[3], "attempts": r[4],
                   "dispatches": r[5], "error": r[6], "final": json.loads(r[7]) if r[7] else {}, "wall_s": r[8],
                   "worker": r[9], "finished": r[10]}
            if series:
                rec["series"] = json.loads(r[11]) if r[11] else {}
            out.append(rec)
        return out
