"""Where a sweep's runs execute: a local process pool, or Ray.

Both take a :class:`solvers.sweep.SweepPlan` and batches of run indices, build the model once per
worker (the pool's initialiser, the Ray actor's constructor: never per run) and yield each batch's
results as it finishes, in completion order, so the caller can commit it at once. Only a bounded
number of batches is in flight (two per worker), so stopping the iteration (cancellation) leaves
little running and memory does not grow with the sweep.

The local pool starts its workers with ``forkserver``: forking the server (its threads, its event
loop) is unsafe, and a fresh interpreter per worker (``spawn``) pays every import again; the fork
server imports the solver modules once and forks each worker from that clean process.

A worker dies with the process that started the sweep (:class:`ProcessGuard`, in the pool's
initialiser): it watches that process through a pidfd and exits the moment it ends, and it has
``PR_SET_PDEATHSIG`` set, so the kernel kills it if its fork server dies. The fork server exits
on its own once no worker holds its pipe, and the resource tracker once nobody holds its own, so
killing the server (SIGKILL) leaves nothing running. In case something survives even so (a
worker stuck where no Python runs), every worker and fork server records itself in
``DATA_DIR/sweep-processes`` (pid, start time, and the server it belongs to), and a server
starting on that directory kills the recorded processes whose server is gone
(:func:`reap_orphans`). Only the local engine is guarded this way; a Ray instance has its own
processes and their fate-sharing with the driver.
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import select
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import forkserver
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from solvers.sweep import SweepPlan

log = logging.getLogger("stribeck.sweeps")

ENGINES = ("local", "ray")
RAY_EXTRA_HINT = "the 'ray' engine needs Ray: pip install 'stribeck[ray]'"


class EngineUnavailable(RuntimeError):
    """The engine cannot run here (Ray not installed, cluster unreachable); the message says why."""


def default_workers(leave_free: int = 0) -> int:
    """Usable cores minus ``leave_free``, at least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    return max(1, cores - leave_free)


def batches(indices: Sequence[int], size: int) -> list[list[int]]:
    return [list(indices[i:i + size]) for i in range(0, len(indices), size)]


#: What the fork server imports once for every worker it forks (the plan's execution stack).
FORK_SERVER_PRELOAD = ["solvers.sweep.worker"]


def fork_server_context():
    """The ``forkserver`` context, its fork server started (once per process; it imports
    :data:`FORK_SERVER_PRELOAD` in the background and serves every later pool). Called early (the
    ``stribeck sweep`` command does, before it imports the stack itself), its imports overlap the
    caller's."""
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(FORK_SERVER_PRELOAD)
    forkserver.ensure_running()
    return context


def _start_time(pid: int) -> int | None:
    """When process ``pid`` started (clock ticks since boot, /proc): with the pid, it names one
    process for good, whatever pid reuse does later. None when there is no such process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return int(stat.rsplit(")", 1)[1].split()[19])


def _alive(pid: int, start: int | None) -> bool:
    return start is not None and _start_time(pid) == start


#: prctl(2) option: the signal the kernel sends this process when its parent dies.
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class ProcessGuard:
    """Ties a sweep's worker processes to the process that started them (the server, or the CLI):
    picklable, handed to each worker's initialiser. ``registry``: where workers record themselves
    for :func:`reap_orphans` (None: not recorded)."""

    owner_pid: int
    owner_start: int | None
    registry: str | None = None

    @classmethod
    def here(cls, registry: str | Path | None = None) -> ProcessGuard:
        return cls(os.getpid(), _start_time(os.getpid()), str(registry) if registry is not None else None)

    def adopt(self) -> None:
        """In a worker: die with the fork server (the kernel's parent-death signal) and with the owner
        (a thread waiting on its pidfd); then record this worker and its fork server."""
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        except (OSError, AttributeError):  # not Linux: the owner watch below still holds
            pass
        try:
            pidfd = os.pidfd_open(self.owner_pid)
        except (AttributeError, OSError):
            pidfd = None
        if not _alive(self.owner_pid, self.owner_start):  # gone already (or its pid reused)
            os._exit(1)
        threading.Thread(target=self._exit_with_owner, args=(pidfd,), name="owner-watch", daemon=True).start()
        if self.registry is not None:
            for pid in (os.getpid(), os.getppid()):
                self._record(pid)

    def _exit_with_owner(self, pidfd: int | None) -> None:
        if pidfd is not None:
            select.select([pidfd], [], [])  # readable once the owner has exited
        else:
            while _alive(self.owner_pid, self.owner_start):
                time.sleep(1.0)
        os._exit(1)

    def _record(self, pid: int) -> None:
        folder = Path(self.registry)
        folder.mkdir(parents=True, exist_ok=True)
        entry = folder / f"{pid}-{_start_time(pid)}"
        if not entry.exists():
            entry.write_text(f"{self.owner_pid} {self.owner_start}\n")

    def forget_exited(self) -> None:
        """Drop this owner's records of processes that have exited (after a pool shut down)."""
        for entry, pid, start, owner in _records(self.registry):
            if owner == (self.owner_pid, self.owner_start) and not _alive(pid, start):
                entry.unlink(missing_ok=True)


def _records(registry: str | Path | None) -> Iterator[tuple[Path, int, int, tuple[int, int | None]]]:
    """(entry, pid, start time, (owner pid, owner start)) of each readable record in ``registry``."""
    folder = Path(registry) if registry is not None else None
    if folder is None or not folder.is_dir():
        return
    for entry in folder.iterdir():
        try:
            pid, start = (int(part) for part in entry.name.split("-"))
            owner_pid, owner_start = entry.read_text().split()
            yield entry, pid, start, (int(owner_pid), None if owner_start == "None" else int(owner_start))
        except (OSError, ValueError):
            entry.unlink(missing_ok=True)  # half-written by a process killed meanwhile


def reap_orphans(registry: str | Path) -> list[int]:
    """Kill the recorded sweep processes whose owner is gone (a server killed with SIGKILL, whose
    workers did not follow it), forget the records of processes that have ended; returns the pids
    killed. Records of a live owner (another server on the same data directory) are left alone."""
    killed = []
    for entry, pid, start, (owner_pid, owner_start) in _records(registry):
        if _alive(owner_pid, owner_start):
            continue
        if _alive(pid, start):
            try:
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
            except OSError:
                pass
        entry.unlink(missing_ok=True)
    if killed:
        log.warning("killed %d sweep processes left by a server that is gone: %s", len(killed), killed)
    return killed


def _local_initialiser(plan: SweepPlan, niceness: int, guard: ProcessGuard | None = None) -> None:
    from solvers.sweep import worker as sweep_worker

    if guard is not None:
        guard.adopt()
    if niceness:
        os.nice(niceness)
    sweep_worker.install(plan)


class LocalEngine:
    """A process pool on this machine; ``niceness`` > 0 lowers the workers' CPU priority (the server
    does, so its event loop keeps answering while a sweep runs). The workers die with the process
    that runs the pool; with ``registry``, they record themselves there (:class:`ProcessGuard`)."""

    name = "local"

    def __init__(self, workers: int | None = None, niceness: int = 0, registry: str | Path | None = None):
        self.workers = workers or default_workers()
        self.niceness = niceness
        self.registry = registry

    def run(self, plan: SweepPlan, indices: Sequence[int], batch_size: int = 1) -> Iterator[list[dict[str, Any]]]:
        from solvers.sweep import worker as sweep_worker

        todo = iter(batches(indices, batch_size))
        guard = ProcessGuard.here(self.registry)
        pool = ProcessPoolExecutor(min(self.workers, max(1, len(indices))), mp_context=fork_server_context(),
                                   initializer=_local_initialiser, initargs=(plan, self.niceness, guard))
        pending: set[Future] = set()
        try:
            for batch in todo:
                pending.add(pool.submit(sweep_worker.execute, batch))
                if len(pending) >= 2 * self.workers:
                    break
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                results = []
                for future in finished:
                    batch = next(todo, None)
                    if batch is not None:
                        pending.add(pool.submit(sweep_worker.execute, batch))
                    results.extend(future.result())
                # The batches that finished while the caller was busy go back as one list: the
                # caller commits them in one transaction, so a driver that falls behind (short
                # runs, no core of its own) catches up instead of paying one commit per batch.
                yield results
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
            guard.forget_exited()


def ray_module():
    try:
        import ray
    except ImportError:
        raise EngineUnavailable(RAY_EXTRA_HINT) from None
    return ray


class RayEngine:
    """Ray actors, one per worker, each holding the plan and its model.

    ``address`` (or ``RAY_ADDRESS``) names an existing cluster; without either a local Ray
    instance is started with ``workers`` CPUs and shut down after the sweep. A cluster's workers
    must be able to import this package (install it there, or pass a runtime environment)."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        self.workers = workers or default_workers()
        self.address = address or os.environ.get("RAY_ADDRESS") or None

    def run(self, plan: SweepPlan, indices: Sequence[int], batch_size: int = 1) -> Iterator[list[dict[str, Any]]]:
        ray = ray_module()
        started_here = not ray.is_initialized()
        if started_here:
            try:
                if self.address:
                    ray.init(address=self.address, log_to_driver=False)
                else:
                    # A loaded machine can take longer than Ray's default 10 s to register the raylet
                    # (the knob its start-up error names); give a local instance a minute.
                    os.environ.setdefault("RAY_raylet_start_wait_time_s", "60")
                    # address="local": a new instance even when `ray start` left a cluster on this
                    # machine (without it ray.init joins that cluster, and refuses num_cpus there).
                    ray.init(address="local", num_cpus=self.workers, include_dashboard=False, log_to_driver=False)
            except Exception as exc:  # ConnectionError and Ray's own errors: the cluster is not usable
                raise EngineUnavailable(f"cannot start or reach Ray ({self.address or 'local'}): {exc}") from None
        from ray.util import ActorPool

        actor_class = ray.remote(num_cpus=1)(_RaySweepWorker)
        plan_ref = ray.put(plan)
        actors = [actor_class.remote(plan_ref) for _ in range(min(self.workers, max(1, len(indices))))]
        pool = ActorPool(actors)
        try:
            todo = batches(indices, batch_size)
            yield from pool.map_unordered(lambda actor, batch: actor.execute.remote(batch), todo)
        finally:
            for actor in actors:
                ray.kill(actor)
            if started_here:
                ray.shutdown()


class _RaySweepWorker:
    """A Ray actor: the plan's :class:`solvers.sweep.PlanWorker`, built once in its process."""

    def __init__(self, plan: SweepPlan):
        from solvers.sweep import PlanWorker

        self.worker = PlanWorker(plan)

    def execute(self, batch: list[int]) -> list[dict[str, Any]]:
        return self.worker.execute(batch)


def make_engine(name: str, workers: int | None = None, *, niceness: int = 0, ray_address: str | None = None,
                registry: str | Path | None = None):
    if name == "local":
        return LocalEngine(workers, niceness, registry)
    if name == "ray":
        ray_module()  # fail now, before any job is created, when the extra is missing
        return RayEngine(workers, ray_address)
    raise EngineUnavailable(f"unknown engine {name!r}; one of {', '.join(ENGINES)}")
