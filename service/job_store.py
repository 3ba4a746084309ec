"""Durable jobs in one SQLite file: the job table, and the finished rows of each job.

A job is a row of ``jobs``: its ``kind`` (``sweep``, ``simulate``, ``compare``; any long-running
work fits), the spec it was created from (JSON), ``state``, ``runs_done`` of ``runs_total``, the
``progress`` fraction a single long run reports, timestamps, a JSON ``result`` once done and the
``error`` once failed, the runner's ``owner`` token and ``heartbeat``, the ``cancel_requested``
flag, ``crashes`` (how often its runner died while it ran) and ``owner_key`` (the identity of the
API key that created it, never the key). A sweep's finished pieces are rows of ``job_rows`` keyed
by (job, run index): each batch of finished runs is one transaction, so a process killed at any
moment leaves every committed run on disk and none twice, and a resumed job redoes only the
indices that are missing (:meth:`JobStore.missing`).

The life of a job is this state machine; each arrow is one ``UPDATE`` in one transaction, so any
process sharing the file (several server workers, a restarted server, the CLI) sees either the
state before or the state after, and a transition whose precondition no longer holds (another
process got there first) changes nothing::

    create            -> queued
    add_finished      -> done                          (work done outside the queue: a synchronous plan)
    claim             queued, not flagged           -> running (under its owner, heart-beating)
    cancel            queued                        -> cancelled (and flagged)
                      running                       -> running, flagged (the runner reads the flag between steps)
                      done | failed | cancelled     -> unchanged
    finish            running (this owner)          -> done | failed | cancelled
    release           running (this owner), flagged -> cancelled        (a stop, a drain: SIGTERM)
                      running (this owner)          -> queued           (runs again after the restart)
    recover           running (an owner that died or stopped heart-beating for the grace period):
                        flagged                     -> cancelled
                        crashes + 1 >= max_crashes  -> failed           (it keeps killing its server)
                        otherwise                   -> queued, crashes + 1
    reopen            any                           -> queued, unflagged (the CLI's rerun of a sweep)

So a flagged job always ends ``cancelled`` wherever it leaves ``running``, and a queued job is
never flagged (cancelling it cancels it): the queue bound counts only queued, unflagged jobs
(:meth:`JobStore.create`), and a store written before this rule has its queued, flagged jobs
folded into ``cancelled`` when it is opened. A committed row of a sweep resets ``crashes``: a job
that makes progress between crashes is not the cause of them.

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
#: A job whose runner died this many times while it ran is failed instead of queued again.
MAX_CRASHES = 3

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
    progress REAL,
    crashes INTEGER NOT NULL DEFAULT 0,
    owner_key TEXT
);
CREATE TABLE IF NOT EXISTS job_rows (
    job_id TEXT NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
    run_index INTEGER NOT NULL,
    row TEXT NOT NULL,
    PRIMARY KEY (job_id, run_index)
);
"""

_ADDED_COLUMNS = {"progress": "REAL", "crashes": "INTEGER NOT NULL DEFAULT 0", "owner_key": "TEXT"}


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
    crashes: int = 0
    owner_key: str | None = None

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
            # Columns a store written by an earlier version lacks.
            for name, declaration in _ADDED_COLUMNS.items():
                if name not in columns:
                    db.execute(f"ALTER TABLE jobs ADD COLUMN {name} {declaration}")
            # Such a store may hold queued jobs with the flag set, which no driver would ever take.
            db.execute("UPDATE jobs SET state = 'cancelled', finished = ? WHERE state = 'queued' AND cancel_requested = 1",
                       (time.time(),))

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
               queue_limit: int | None = None, lane: Iterable[str] | None = None, owner_key: str | None = None) -> Job:
        """Queue a new job. With ``queue_limit``, raises :class:`QueueFull` instead when that many jobs
        of the kinds in ``lane`` (default: this kind) wait already; the count and the insert are one
        transaction, so concurrent callers cannot overshoot the bound."""
        job_id = job_id or uuid.uuid4().hex
        with self._transaction() as db:
            if queue_limit is not None:
                queued = self._waiting(db, list(lane) if lane is not None else [kind])
                if queued >= queue_limit:
                    raise QueueFull(f"{queued} jobs queued (limit {queue_limit})")
            db.execute(
                "INSERT INTO jobs (id, kind, spec, state, runs_total, created, owner_key) VALUES (?, ?, ?, 'queued', ?, ?, ?)",
                (job_id, kind, json.dumps(spec, allow_nan=False), int(runs_total), time.time(), owner_key),
            )
        return self.get(job_id)

    def add_finished(self, kind: str, spec: dict[str, Any], result: dict[str, Any], job_id: str | None = None, *,
                     owner_key: str | None = None) -> Job:
        """Store work done outside the queue (a synchronous plan) as a finished job of ``owner_key``,
        in one insert: no driver ever sees it queued."""
        job_id = job_id or uuid.uuid4().hex
        now = time.time()
        with self._transaction() as db:
            db.execute(
                "INSERT INTO jobs (id, kind, spec, state, runs_total, runs_done, created, started, finished, result, "
                "progress, owner_key) VALUES (?, ?, ?, 'done', 1, 1, ?, ?, ?, ?, 1.0, ?)",
                (job_id, kind, json.dumps(spec, allow_nan=False), now, now, now, json.dumps(result, allow_nan=False),
                 owner_key),
            )
        return self.get(job_id)

    def waiting(self, kinds: Iterable[str]) -> int:
        """How many jobs of ``kinds`` wait to run: what the queue bound counts."""
        with self._connect() as db:
            return self._waiting(db, list(kinds))

    @staticmethod
    def _waiting(db: sqlite3.Connection, kinds: list[str]) -> int:
        # A flagged job is on its way out (cancelled at its next transition): it never holds a place.
        return db.execute(f"SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND cancel_requested = 0 "
                          f"AND kind IN ({', '.join('?' * len(kinds))})", kinds).fetchone()[0]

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

    def claim(self, job_id: str, owner: str) -> bool:
        """queued, not flagged -> running under ``owner``. Returns whether this claimant won."""
        now = time.time()
        with self._transaction() as db:
            cursor = db.execute(
                "UPDATE jobs SET state = 'running', owner = ?, heartbeat = ?, started = COALESCE(started, ?) "
                "WHERE id = ? AND state = 'queued' AND cancel_requested = 0",
                (owner, now, now, job_id),
            )
            return cursor.rowcount == 1

    def add_rows(self, job_id: str, rows: Iterable[tuple[int, dict[str, Any]]], owner: str | None = None) -> int:
        """Commit finished rows (run index, row) in one transaction; an index already stored is kept
        as it was (no duplicates). Refreshes the heartbeat; returns the new ``runs_done``."""
        encoded = [(job_id, int(i), json.dumps(row, allow_nan=False)) for i, row in rows]
        with self._transaction() as db:
            db.executemany("INSERT OR IGNORE INTO job_rows (job_id, run_index, row) VALUES (?, ?, ?)", encoded)
            done = db.execute("SELECT COUNT(*) FROM job_rows WHERE job_id = ?", (job_id,)).fetchone()[0]
            db.execute("UPDATE jobs SET runs_done = ?, heartbeat = ?, crashes = 0 WHERE id = ?", (done, time.time(), job_id))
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
        """queued -> cancelled; running -> flagged (its runner stops at its next check); a final job
        stays as it is."""
        with self._transaction() as db:
            db.execute("UPDATE jobs SET cancel_requested = 1, "
                       "state = CASE state WHEN 'queued' THEN 'cancelled' ELSE state END, "
                       "finished = CASE state WHEN 'queued' THEN ? ELSE finished END "
                       "WHERE id = ? AND state IN ('queued', 'running')", (time.time(), job_id))
        return self.get(job_id)

    def cancel_requested(self, job_id: str) -> bool:
        with self._connect() as db:
            row = db.execute("SELECT cancel_requested FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return bool(row and row[0])

    def finish(self, job_id: str, state: str, result: dict[str, Any] | None = None, error: str | None = None,
               owner: str | None = None) -> bool:
        """running -> ``state`` (done, failed or cancelled); with ``owner``, only while that owner holds
        the job (a runner that lost it, e.g. to recovery after a long stall, changes nothing).
        Returns whether the job was finished here."""
        if state not in FINAL_STATES:
            raise ValueError(f"state: must be one of {', '.join(FINAL_STATES)}, got {state!r}")
        with self._transaction() as db:
            cursor = db.execute(
                "UPDATE jobs SET state = ?, finished = ?, owner = NULL, result = ?, error = ? "
                "WHERE id = ? AND state = 'running' AND (? IS NULL OR owner = ?)",
                (state, time.time(), json.dumps(result, allow_nan=False) if result is not None else None, error,
                 job_id, owner, owner),
            )
            return cursor.rowcount == 1

    def release(self, job_id: str, owner: str | None = None) -> str:
        """A runner lets go of its job (the server stops): running -> cancelled when the job is
        flagged, else -> queued (another runner may claim it). Returns the job's state after."""
        with self._transaction() as db:
            db.execute(
                "UPDATE jobs SET owner = NULL, progress = NULL, "
                "state = CASE cancel_requested WHEN 1 THEN 'cancelled' ELSE 'queued' END, "
                "finished = CASE cancel_requested WHEN 1 THEN ? ELSE finished END "
                "WHERE id = ? AND state = 'running' AND (? IS NULL OR owner = ?)",
                (time.time(), job_id, owner, owner),
            )
            return db.execute("SELECT state FROM jobs WHERE id = ?", (job_id,)).fetchone()[0]

    def recover(self, job_id: str, dead_owner: str | None, max_crashes: int = MAX_CRASHES) -> bool:
        """A running job whose runner ``dead_owner`` is gone: cancelled when flagged, failed once its
        runner has died ``max_crashes`` times while it ran, else queued again. Changes nothing when
        the job has moved on (another process recovered or finished it first)."""
        error = (f"its runner stopped without finishing or releasing it {max_crashes} times (a killed or "
                 "crashed server); it is not run again")
        with self._transaction() as db:
            cursor = db.execute(
                "UPDATE jobs SET owner = NULL, progress = NULL, crashes = crashes + 1, "
                "state = CASE WHEN cancel_requested = 1 THEN 'cancelled' "
                "             WHEN crashes + 1 >= ? THEN 'failed' ELSE 'queued' END, "
                "finished = CASE WHEN cancel_requested = 1 OR crashes + 1 >= ? THEN ? ELSE finished END, "
                "error = CASE WHEN cancel_requested = 0 AND crashes + 1 >= ? THEN ? ELSE error END "
                "WHERE id = ? AND state = 'running' AND owner IS ?",
                (max_crashes, max_crashes, time.time(), max_crashes, error, job_id, dead_owner),
            )
            return cursor.rowcount == 1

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
