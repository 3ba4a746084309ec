"""Durable jobs in one SQLite file: the job table, and the finished rows of each job.

A job is a row of ``jobs``: its ``kind`` (``sweep``, ``simulate``, ``compare``; any long-running
work fits), the spec it was created from (JSON), ``state`` (queued | running | done | failed |
cancelled), ``runs_done`` of ``runs_total``, the ``progress`` fraction a single long run reports,
timestamps, a JSON ``result`` once done and the ``error`` once failed. A sweep's finished pieces
are rows of ``job_rows`` keyed by (job, run index): each batch of finished runs is one
transaction, so a process killed at any moment leaves every committed run on disk and none twice,
and a resumed job redoes only the indices that are missing (:meth:`JobStore.missing`).

Cancellation and ownership go through the table too, so any process sharing the file (several
server workers, a restarted server, the CLI) sees them: ``cancel`` sets a flag the running driver
reads between batches; a driver ``claim``s a job by writing its owner token, and a job whose owner
stopped heart-beating is free to claim again (a restart resumes it).

SQLite runs in WAL mode (readers do not block the writer); every call opens its own short
connection, so the store is safe to share between threads.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import time
import uuid
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

STATES = ("queued", "running", "done", "failed", "cancelled")
FINAL_STATES = ("done", "failed", "cancelled")
#: A running job whose owner has not written a heartbeat for this long is taken to be orphaned.
STALE_AFTER_SECONDS = 30.0

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    spec TEXT NOT NULL,
    state TEXT NOT NULL,
    runs_total INTEGER NOT NULL,
    runs_done INTEGER NOT NULL DEFAULT 0,
    created REAL NOT NULL,
    started REAL,
    finished REAL,
    heartbeat REAL,
    owner TEXT,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    error TEXT,
    result TEXT,
    progress REAL
);
CREATE TABLE IF NOT EXISTS job_rows (
    job_id TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    run_index INTEGER NOT NULL,
    row TEXT NOT NULL,
    PRIMARY KEY (job_id, run_index)
);
"""


@dataclass(frozen=True)
class Job:
    id: str
    kind: str
    spec: dict[str, Any]
    state: str
    runs_total: int
    runs_done: int
    created: float
    started: float | None
    finished: float | None
    heartbeat: float | None
    owner: str | None
    cancel_requested: bool
    error: str | None
    result: dict[str, Any] | None
    progress: float | None = None

    @property
    def final(self) -> bool:
        return self.state in FINAL_STATES

    @property
    def fraction_done(self) -> float:
        """0-1: 1 once done; else the reported ``progress``, else ``runs_done / runs_total``."""
        if self.state == "done":
            return 1.0
        if self.progress is not None:
            return self.progress
        return self.runs_done / self.runs_total if self.runs_total else 0.0


class JobNotFound(KeyError):
    pass


class QueueFull(RuntimeError):
    """:meth:`JobStore.create` found ``queue_limit`` jobs of the same lane queued already."""


class JobStore:
    """The job table in ``path`` (created with its directory when missing)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.executescript(_SCHEMA)
            columns = {row[1] for row in db.execute("PRAGMA table_info(jobs)")}
            if "progress" not in columns:  # a store written before single runs reported progress
                db.execute("ALTER TABLE jobs ADD COLUMN progress REAL")

    @contextlib.contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
        try:
            db.execute("PRAGMA foreign_keys=ON")
            db.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL: a commit survives a process kill
            yield db
        finally:
            db.close()

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._connect() as db:
            db.execute("BEGIN IMMEDIATE")
            try:
                yield db
            except BaseException:
                db.execute("ROLLBACK")
                raise
            db.execute("COMMIT")

    def create(self, kind: str, spec: dict[str, Any], runs_total: int, job_id: str | None = None, *,
               queue_limit: int | None = None, lane: Iterable[str] | None = None) -> Job:
        """Queue a new job. With ``queue_limit``, raises :class:`QueueFull` instead when that many jobs
        of the kinds in ``lane`` (default: this kind) are queued already; the count and the insert
        are one transaction, so concurrent callers cannot overshoot the bound."""
        job_id = job_id or uuid.uuid4().hex
        with self._transaction() as db:
            if queue_limit is not None:
                kinds = list(lane) if lane is not None else [kind]
                queued = db.execute(
                    f"SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND kind IN ({', '.join('?' * len(kinds))})",
                    kinds,
                ).fetchone()[0]
                if queued >= queue_limit:
                    raise QueueFull(f"{queued} jobs queued (limit {queue_limit})")
            db.execute(
                "INSERT INTO jobs (id, kind, spec, state, runs_total, created) VALUES (?, ?, ?, 'queued', ?, ?)",
                (job_id, kind, json.dumps(spec, allow_nan=False), int(runs_total), time.time()),
            )
        return self.get(job_id)

    def add_finished(self, kind: str, spec: dict[str, Any], result: dict[str, Any], job_id: str | None = None) -> Job:
        """Store work done outside the queue (a synchronous plan) as a finished job, in one insert:
        no driver ever sees it queued."""
        job_id = job_id or uuid.uuid4().hex
        now = time.time()
        with self._transaction() as db:
            db.execute(
                "INSERT INTO jobs (id, kind, spec, state, runs_total, runs_done, created, started, finished, result, "
                "progress) VALUES (?, ?, ?, 'done', 1, 1, ?, ?, ?, ?, 1.0)",
                (job_id, kind, json.dumps(spec, allow_nan=False), now, now, now, json.dumps(result, allow_nan=False)),
            )
        return self.get(job_id)

    def get(self, job_id: str) -> Job:
        with self._connect() as db:
            row = db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
            names = [c[0] for c in db.execute("SELECT * FROM jobs LIMIT 0").description]
        if row is None:
            raise JobNotFound(job_id)
        return _job(dict(zip(names, row)))

    def jobs(self, kind: str | None = None, states: Iterable[str] | None = None) -> list[Job]:
        query, args = "SELECT * FROM jobs WHERE 1=1", []
        if kind is not None:
            query += " AND kind = ?"
            args.append(kind)
        if states is not None:
            states = list(states)
            query += f" AND state IN ({', '.join('?' * len(states))})"
            args.extend(states)
        with self._connect() as db:
            cursor = db.execute(query + " ORDER BY created", args)
            names = [c[0] for c in cursor.description]
            return [_job(dict(zip(names, row))) for row in cursor.fetchall()]

    def claim(self, job_id: str, owner: str, stale_after: float = STALE_AFTER_SECONDS) -> bool:
        """Make ``owner`` the job's runner if it is queued, or running with a silent owner.
        Returns whether the claim succeeded (at most one claimant wins)."""
        now = time.time()
        with self._transaction() as db:
            cursor = db.execute(
                "UPDATE jobs SET state = 'running', owner = ?, heartbeat = ?, started = COALESCE(started, ?) "
                "WHERE id = ? AND cancel_requested = 0 AND (state = 'queued' OR "
                "(state = 'running' AND (owner IS NULL OR owner = ? OR heartbeat IS NULL OR heartbeat < ?)))",
                (owner, now, now, job_id, owner, now - stale_after),
            )
            return cursor.rowcount == 1

    def add_rows(self, job_id: str, rows: Iterable[tuple[int, dict[str, Any]]], owner: str | None = None) -> int:
        """Commit finished rows (run index, row) in one transaction; an index already stored is kept
        as it was (no duplicates). Refreshes the heartbeat; returns the new ``runs_done``."""
        encoded = [(job_id, int(i), json.dumps(row, allow_nan=False)) for i, row in rows]
        with self._transaction() as db:
            db.executemany("INSERT OR IGNORE INTO job_rows (job_id, run_index, row) VALUES (?, ?, ?)", encoded)
            done = db.execute("SELECT COUNT(*) FROM job_rows WHERE job_id = ?", (job_id,)).fetchone()[0]
            db.execute("UPDATE jobs SET runs_done = ?, heartbeat = ? WHERE id = ?", (done, time.time(), job_id))
        return int(done)

    def set_progress(self, job_id: str, fraction: float) -> None:
        """Record a single run's progress (0-1) and refresh the heartbeat."""
        with self._transaction() as db:
            db.execute("UPDATE jobs SET progress = ?, heartbeat = ? WHERE id = ?",
                       (min(1.0, max(0.0, float(fraction))), time.time(), job_id))

    def heartbeat(self, job_id: str) -> None:
        with self._transaction() as db:
            db.execute("UPDATE jobs SET heartbeat = ? WHERE id = ?", (time.time(), job_id))

    def done_indices(self, job_id: str) -> set[int]:
        with self._connect() as db:
            return {r[0] for r in db.execute("SELECT run_index FROM job_rows WHERE job_id = ?", (job_id,))}

    def missing(self, job_id: str) -> list[int]:
        """Run indices of the job not finished yet, in order."""
        done = self.done_indices(job_id)
        return [i for i in range(self.get(job_id).runs_total) if i not in done]

    def rows(self, job_id: str) -> list[dict[str, Any]]:
        """The finished rows, in run-index order."""
        with self._connect() as db:
            cursor = db.execute("SELECT row FROM job_rows WHERE job_id = ? ORDER BY run_index", (job_id,))
            return [json.loads(r[0]) for r in cursor]

    def cancel(self, job_id: str) -> Job:
        """Ask the job to stop; a job not started yet is cancelled at once. Final jobs are left as they are."""
        now = time.time()
        with self._transaction() as db:
            db.execute("UPDATE jobs SET cancel_requested = 1 WHERE id = ? AND state NOT IN ('done', 'failed', 'cancelled')",
                       (job_id,))
            db.execute("UPDATE jobs SET state = 'cancelled', finished = ? WHERE id = ? AND state = 'queued'", (now, job_id))
        return self.get(job_id)

    def cancel_requested(self, job_id: str) -> bool:
        with self._connect() as db:
            row = db.execute("SELECT cancel_requested FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return bool(row and row[0])

    def finish(self, job_id: str, state: str, result: dict[str, Any] | None = None, error: str | None = None) -> None:
        if state not in FINAL_STATES:
            raise ValueError(f"state: must be one of {', '.join(FINAL_STATES)}, got {state!r}")
        with self._transaction() as db:
            db.execute(
                "UPDATE jobs SET state = ?, finished = ?, owner = NULL, result = ?, error = ? WHERE id = ?",
                (state, time.time(), json.dumps(result, allow_nan=False) if result is not None else None, error, job_id),
            )

    def release(self, job_id: str) -> None:
        """Put a running job back in the queue (its runner stops; another may claim it)."""
        with self._transaction() as db:
            db.execute("UPDATE jobs SET state = 'queued', owner = NULL, progress = NULL WHERE id = ? AND state = 'running'",
                       (job_id,))

    def reopen(self, job_id: str) -> None:
        """Queue a stopped job again (the CLI's rerun of an interrupted or cancelled sweep)."""
        with self._transaction() as db:
            db.execute("UPDATE jobs SET state = 'queued', cancel_requested = 0, finished = NULL, owner = NULL, "
                       "error = NULL WHERE id = ?", (job_id,))


def _job(row: dict[str, Any]) -> Job:
    row["spec"] = json.loads(row["spec"])
    row["result"] = json.loads(row["result"]) if row["result"] is not None else None
    row["cancel_requested"] = bool(row["cancel_requested"])
    return Job(**row)
