"""The server's durable jobs: one SQLite store, driver threads per lane, resumed after a restart.

Every long piece of work the server queues is a job of :class:`service.job_store.JobStore` in
``DATA_DIR/jobs.sqlite``: sweeps (:mod:`service.sweeps`) and the queued forms of ``/v1/simulate``
and ``/v1/compare`` (:mod:`service.simulation_runs`). A job's *kind* names the function that runs
it; its *lane* is the queue it waits in and the driver threads that take it from there:

- ``sweep``: ``max_running_sweeps`` drivers, each waiting on a sweep engine's worker processes;
- ``simulation``: ``max_jobs`` drivers, each taking a slot of the request pool
  (:class:`service.jobs.JobPool`) before it claims a job, so queued runs and synchronous requests
  share one bound on CPU-heavy work: where a request finding every slot busy gets 429, a job waits.

A lane holds at most ``max_queued_jobs`` waiting jobs; one more is refused with 429 and
``Retry-After``, checked before anything costly is done with the request (:meth:`JobQueue.ensure_room`)
and again, atomically, when the job is written. Drivers claim queued jobs in the order they came.
The transitions of a job are those of the store's state machine (:mod:`service.job_store`); this
module decides when each happens:

- a driver *claims* a queued job and runs it; the run *finishes* it (done, failed, cancelled) or,
  when the server stops (SIGTERM, the lifespan's end), *releases* it: queued again, or cancelled
  if it was flagged meanwhile;
- ``DELETE`` *cancels*: a queued job at once, a running one through the flag its run reads between
  steps (and at once when its runner is already dead);
- a running job whose runner is gone (its process ended: a killed server) or silent (no heartbeat
  for ``job_heartbeat_grace_seconds``) is *recovered* by the drivers, at start-up and then at every
  poll: cancelled if flagged, failed after ``MAX_CRASHES`` such deaths, else queued to run again (a
  sweep resumes with its missing runs, a single run starts again).

A result is written to the store when its job finishes, so nothing finished is lost when the
process is killed. With API keys configured, a job belongs to the key that created it (the store
keeps a one-way identity of the key, :func:`service.security.key_identity`): for another key it
does not exist (404, as an unknown id).
"""

from __future__ import annotations

import logging
import os
import sqlite3
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .job_store import MAX_CRASHES, Job, JobNotFound, JobStore, QueueFull
from .problems import ServiceError

log = logging.getLogger("stribeck.jobs")


@dataclass(frozen=True)
class JobContext:
    """What a running job gets from its driver: the owner token it holds the job under, and
    ``stopping()``, true once the server is shutting down (the job then releases itself)."""

    owner: str
    stopping: Callable[[], bool]


#: ``run(store, job, context)``: does the work, then finishes (``store.finish``) or releases the job.
JobRunner = Callable[[JobStore, Job, JobContext], None]


@dataclass(frozen=True)
class JobKind:
    name: str
    lane: str
    run: JobRunner


@dataclass(frozen=True)
class Lane:
    name: str
    drivers: int
    slots: Any = None  # a JobPool whose slot a driver holds while it runs a job, or None


class JobQueue:
    POLL_SECONDS = 1.0
    HEARTBEAT_SECONDS = 5.0

    def __init__(self, settings, pool=None):
        self.owner = f"server-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        self.path = Path(settings.data_dir) / "jobs.sqlite"
        self.queue_limit = settings.max_queued_jobs
        self.retry_after = str(settings.retry_after_seconds)
        self.heartbeat_grace = settings.job_heartbeat_grace_seconds
        self.base_url = settings.public_base_url or ""  # of the links in a job's status
        self._recovered_at = float("-inf")  # monotonic time of the last recovery pass
        self.lanes = {
            "sweep": Lane("sweep", settings.max_running_sweeps),
            "simulation": Lane("simulation", settings.max_jobs, pool),
        }
        self.kinds: dict[str, JobKind] = {}
        self._store: JobStore | None = None
        self._lock = threading.Lock()
        self._recovering = threading.Lock()
        self._wake = {name: threading.Event() for name in self.lanes}
        self.stopping = threading.Event()
        self._threads: list[threading.Thread] = []
        self._running: set[str] = set()

    def register(self, kind: JobKind) -> None:
        if kind.lane not in self.lanes:
            raise ValueError(f"lane: one of {', '.join(self.lanes)}, got {kind.lane!r}")
        self.kinds[kind.name] = kind

    def _kinds_of(self, lane: str) -> list[str]:
        return [name for name, kind in self.kinds.items() if kind.lane == lane]

    @property
    def store(self) -> JobStore:
        with self._lock:
            if self._store is None:
                try:
                    self._store = JobStore(self.path)
                except (OSError, sqlite3.Error) as exc:
                    # The path and the OS's words go to the server's log only: a client learns nothing
                    # of the server's file system.
                    log.warning("the job store %s cannot be opened: %s", self.path, exc)
                    raise ServiceError(503, "the job store cannot be opened; the server's STRIBECK_DATA_DIR must be a "
                                            "writable directory", code="store_unavailable",
                                       headers={"Retry-After": self.retry_after}) from None
            return self._store

    # --- life cycle -------------------------------------------------------------------------------

    def start(self) -> None:
        """Open the store when it exists (unfinished jobs resume without waiting for a request) and
        start the drivers of every lane that has a kind."""
        if self.path.exists():
            try:
                self.store  # noqa: B018
            except ServiceError:
                pass  # logged with the reason; job routes answer 503 until the store opens
            else:
                self._recover()
        for lane in self.lanes.values():
            if not self._kinds_of(lane.name):
                continue
            for i in range(lane.drivers):
                thread = threading.Thread(target=self._drive, args=(lane,), name=f"{lane.name}-driver-{i}", daemon=True)
                thread.start()
                self._threads.append(thread)

    def stop(self, timeout: float = 30.0) -> None:
        """Stop the drivers; running jobs go back to the queue (a sweep with its finished runs)."""
        self.stopping.set()
        for wake in self._wake.values():
            wake.set()
        for thread in self._threads:
            thread.join(timeout)

    # --- what the routes call ---------------------------------------------------------------------

    def ensure_room(self, kind: str) -> None:
        """429 with Retry-After when the lane of ``kind`` holds ``max_queued_jobs`` waiting jobs: the
        cheap check a route makes before the costly ones (:meth:`submit` checks again, atomically)."""
        if self._store is None and not self.path.exists():
            return
        if self.store.waiting(self._kinds_of(self.kinds[kind].lane)) >= self.queue_limit:
            raise self._queue_full()

    def _queue_full(self) -> ServiceError:
        return ServiceError(429, f"{self.queue_limit} jobs are queued already, the most this server keeps waiting "
                                 "(max_queued_jobs); retry later", code="queue_full",
                            headers={"Retry-After": self.retry_after})

    def submit(self, kind: str, spec: dict[str, Any], runs_total: int = 1, owner_key: str | None = None) -> Job:
        """Queue a job of ``kind`` for ``owner_key``; 429 with Retry-After when its lane's queue is full."""
        lane = self.kinds[kind].lane
        try:
            job = self.store.create(kind, spec, runs_total, queue_limit=self.queue_limit, lane=self._kinds_of(lane),
                                    owner_key=owner_key)
        except QueueFull:
            raise self._queue_full() from None
        self._wake[lane].set()
        return job

    def get(self, job_id: str, kind: str | None = None, noun: str = "job", owner_key: str | None = None) -> Job:
        """The job, or 404 naming ``id``: also when it is of another kind than ``kind``, or belongs
        to another API key than ``owner_key`` (a job created without a key belongs to none)."""
        unknown = ServiceError(404, f"no {noun} {job_id!r}", field="id", code=f"unknown_{noun}")
        if self._store is None and not self.path.exists():
            raise unknown
        try:
            job = self.store.get(job_id)
        except JobNotFound:
            raise unknown from None
        if (kind is not None and job.kind != kind) or (job.owner_key is not None and job.owner_key != owner_key):
            raise unknown
        return job

    def cancel(self, job_id: str, kind: str | None = None, noun: str = "job", owner_key: str | None = None) -> Job:
        """Ask the job to stop (a queued one is cancelled at once, and a running one whose runner
        died too); a finished job stays as it is."""
        self.get(job_id, kind, noun, owner_key)
        job = self.store.cancel(job_id)
        if job.state == "running" and job.owner != self.owner and not _alive(job.owner):
            self.store.recover(job.id, job.owner)
            job = self.store.get(job_id)
        return job

    # --- drivers ----------------------------------------------------------------------------------

    def _claimable(self, lane: Lane) -> list[Job]:
        """Queued jobs of the lane, oldest first (once orphans are recovered: they may be among them)."""
        if self._store is None:
            return []
        self._recover()
        kinds = self._kinds_of(lane.name)
        return [job for job in self._store.jobs(states=("queued",)) if job.kind in kinds and not job.cancel_requested]

    def _claim(self, lane: Lane) -> str | None:
        with self._lock:
            for job in self._claimable(lane):
                if self._store.claim(job.id, self.owner):
                    self._running.add(job.id)
                    return job.id
        return None

    def _recover(self) -> None:
        """Recover the running jobs whose runner is gone or silent (at most once per poll period,
        whichever driver comes first)."""
        now = time.monotonic()
        with self._recovering:
            if now - self._recovered_at < self.POLL_SECONDS:
                return
            self._recovered_at = now
            stale_before = time.time() - self.heartbeat_grace
            for job in self._store.jobs(states=("running",)):
                if job.owner == self.owner:
                    continue  # ours, and running: its heartbeat thread keeps it fresh
                silent = job.heartbeat is None or job.heartbeat < stale_before
                if (silent or not _alive(job.owner)) and self._store.recover(job.id, job.owner, MAX_CRASHES):
                    log.warning("job %s: its runner %s is gone; recovered", job.id, job.owner)

    def _halted(self, lane: Lane) -> bool:
        """The queue is stopping, or the lane's pool is (SIGTERM): take no more jobs."""
        return self.stopping.is_set() or (lane.slots is not None and lane.slots.shutting_down.is_set())

    def _drive(self, lane: Lane) -> None:
        wake = self._wake[lane.name]
        while not self._halted(lane):
            # A slot is taken only when there is a job for it, so an idle driver never makes a
            # request find the pool full; the job stays queued while it waits for the slot.
            if not self._claimable(lane):
                wake.wait(self.POLL_SECONDS)
                wake.clear()
                continue
            if lane.slots is not None and not lane.slots.acquire(self.POLL_SECONDS):
                continue
            job_id = None
            try:
                job_id = self._claim(lane)
                if job_id is not None:
                    self._run(job_id)
            except Exception:  # the job is marked failed in _run; the driver goes on
                log.exception("job %s failed", job_id)
            finally:
                if job_id is not None:
                    with self._lock:
                        self._running.discard(job_id)
                if lane.slots is not None:
                    lane.slots.release()

    def _run(self, job_id: str) -> None:
        store = self.store
        job = store.get(job_id)
        done = threading.Event()

        def beat():
            while not done.wait(self.HEARTBEAT_SECONDS):
                store.heartbeat(job_id)

        pool = self.lanes[self.kinds[job.kind].lane].slots

        def stopping() -> bool:
            return self.stopping.is_set() or (pool is not None and pool.shutting_down.is_set())

        heart = threading.Thread(target=beat, name=f"heartbeat-{job_id[:8]}", daemon=True)
        heart.start()
        try:
            self.kinds[job.kind].run(store, job, JobContext(self.owner, stopping))
        except Exception as exc:
            store.finish(job_id, "failed", error=f"{type(exc).__name__}: {exc}", owner=self.owner)
            raise
        finally:
            done.set()


def _alive(owner: str | None) -> bool:
    """Whether the process named in an owner token (``WHO-PID-...``) still runs on this host."""
    try:
        pid = int((owner or "").split("-")[1])
    except (IndexError, ValueError):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def job_status(job: Job, base_url: str = "") -> dict[str, Any]:
    """A job as the wire's :class:`schemas.jobs.JobStatus`; links start with ``base_url`` (the
    configured public base URL; empty: links relative to the server's root)."""
    links = {"self": f"{base_url}/v1/jobs/{job.id}"}
    if job.kind == "sweep":
        links["sweep"] = f"{base_url}/v1/sweeps/{job.id}"
    if job.kind == "plan":
        links["plan"] = f"{base_url}/v1/plan/{job.id}"
    return {
        "id": job.id,
        "kind": job.kind,
        "state": job.state,
        "progress": job.fraction_done,
        "created": job.created,
        "started": job.started,
        "finished": job.finished,
        "error": job.error,
        "result": job.result if job.state == "done" or job.kind == "sweep" else None,
        "links": links,
    }
