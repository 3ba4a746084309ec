"""Where a sweep's runs execute: a local process pool, or Ray.

Both take a :class:`solvers.sweep.SweepPlan` and batches of run indices, build the model once per
worker (the pool's initialiser, the Ray actor's constructor: never per run) and yield each batch's
results as it finishes, in completion order, so the caller can commit it at once. Only a bounded
number of batches is in flight (two per worker), so stopping the iteration (cancellation) leaves
little running and memory does not grow with the sweep.

The local pool starts its workers with ``forkserver``: forking the server (its threads, its event
loop) is unsafe, and a fresh interpreter per worker (``spawn``) pays every import again; the fork
server imports the solver modules once and forks each worker from that clean process.
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing import forkserver
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from solvers.sweep import SweepPlan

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


def _local_initialiser(plan: SweepPlan, niceness: int) -> None:
    from solvers.sweep import worker as sweep_worker

    if niceness:
        os.nice(niceness)
    sweep_worker.install(plan)


class LocalEngine:
    """A process pool on this machine; ``niceness`` > 0 lowers the workers' CPU priority (the server
    does, so its event loop keeps answering while a sweep runs)."""

    name = "local"

    def __init__(self, workers: int | None = None, niceness: int = 0):
        self.workers = workers or default_workers()
        self.niceness = niceness

    def run(self, plan: SweepPlan, indices: Sequence[int], batch_size: int = 1) -> Iterator[list[dict[str, Any]]]:
        from solvers.sweep import worker as sweep_worker

        todo = iter(batches(indices, batch_size))
        pool = ProcessPoolExecutor(min(self.workers, max(1, len(indices))), mp_context=fork_server_context(),
                                   initializer=_local_initialiser, initargs=(plan, self.niceness))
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


def make_engine(name: str, workers: int | None = None, *, niceness: int = 0, ray_address: str | None = None):
    if name == "local":
        return LocalEngine(workers, niceness)
    if name == "ray":
        ray_module()  # fail now, before any job is created, when the extra is missing
        return RayEngine(workers, ray_address)
    raise EngineUnavailable(f"unknown engine {name!r}; one of {', '.join(ENGINES)}")
