"""A bounded pool for CPU-heavy work (batch, simulate, compare), off the event loop.

At most ``max_jobs`` run at once, each in a worker thread. The threads share the GIL with the event
loop, which still gets it at every switch interval (``STRIBECK_SWITCH_INTERVAL_SECONDS``, 0.5 ms by
default, set in :mod:`service.app`), so resolves keep being answered while a simulation runs
(tests/service/test_jobs.py checks it). A request arriving when all slots are busy is refused at once
with 429 and ``Retry-After`` instead of queueing, so load never piles up. Long jobs get a ``should_stop`` callable
that turns true on their deadline, when the client disconnects, or when the server is shutting down
(SIGTERM), so they stop cleanly between steps.

The slots are shared with the queued jobs of ``/v1/simulate/jobs`` and ``/v1/compare/jobs``
(:mod:`service.job_queue`): their driver threads wait for a slot (:meth:`JobPool.acquire`) where a
request is refused, so ``max_jobs`` bounds all CPU-heavy work at once.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import anyio
from starlette.requests import Request

from .metrics import ServiceMetrics
from .problems import ServiceError


#: Request kinds that have a queued form (``POST /v1/KIND/jobs``), which the 429 points to.
QUEUEABLE = ("simulate", "compare", "plan")


class StopReason:
    def __init__(self) -> None:
        self.reason: str | None = None


class JobPool:
    def __init__(self, max_jobs: int, retry_after_seconds: int, timeout_seconds: float, metrics: ServiceMetrics):
        self.max_jobs = max_jobs
        self.retry_after = str(retry_after_seconds)
        self.timeout_seconds = timeout_seconds
        self.metrics = metrics
        self.shutting_down = threading.Event()
        self._running = 0  # slots taken, by requests and by queued jobs' drivers (under _slots)
        self._slots = threading.Condition()
        self._threads = anyio.CapacityLimiter(max_jobs)

    @property
    def running(self) -> int:
        return self._running

    def _take(self) -> None:
        self._running += 1
        self.metrics.jobs_running.inc()

    def acquire(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for a free slot and take it (a queued job's driver thread)."""
        with self._slots:
            if not self._slots.wait_for(lambda: self._running < self.max_jobs, timeout):
                return False
            self._take()
            return True

    def release(self) -> None:
        with self._slots:
            self._running -= 1
            self.metrics.jobs_running.dec()
            self._slots.notify()

    def _admit(self, kind: str) -> None:
        """Take a slot at once, or refuse (429 when all are busy, 503 when shutting down)."""
        if self.shutting_down.is_set():
            self.metrics.jobs_rejected.labels(kind).inc()
            raise ServiceError(503, "server is shutting down", code="shutting_down", headers={"Retry-After": self.retry_after})
        with self._slots:
            if self._running < self.max_jobs:
                self._take()
                return
        self.metrics.jobs_rejected.labels(kind).inc()
        queue_instead = f", or POST /v1/{kind}/jobs to queue the run" if kind in QUEUEABLE else ""
        raise ServiceError(
            429,
            f"all {self.max_jobs} job slots are busy; retry later{queue_instead}",
            code="too_many_jobs",
            headers={"Retry-After": self.retry_after},
        )

    async def run(
        self, kind: str, job: Callable[[Callable[[], bool]], Any], request: Request | None = None
    ) -> Any:
        """Run ``job(should_stop)`` in a thread and return its result.

        Raises 429/503 when the job cannot be admitted, and 503 (timeout or shutdown) when the job
        raised after ``should_stop`` turned true: whatever it raised then (the simulator's
        ``SimulationCancelled``) is the consequence of being stopped.
        """
        self._admit(kind)
        deadline = time.monotonic() + self.timeout_seconds
        stop = StopReason()
        disconnected = threading.Event()

        def should_stop() -> bool:
            if self.shutting_down.is_set():
                stop.reason = "shutdown"
            elif disconnected.is_set():
                stop.reason = "disconnected"
            elif time.monotonic() > deadline:
                stop.reason = "timeout"
            return stop.reason is not None

        try:
            # The disconnect watcher runs beside the thread; the run's own error comes back as a
            # value (_caught), never through the task group, which would wrap it in an ExceptionGroup.
            async with anyio.create_task_group() as tasks:
                if request is not None:
                    tasks.start_soon(_watch_disconnect, request, disconnected)
                try:
                    result, error = await anyio.to_thread.run_sync(_caught, job, should_stop, limiter=self._threads)
                finally:
                    tasks.cancel_scope.cancel()
        finally:
            self.release()
        if error is None:
            return result
        try:
            if stop.reason is not None:
                raise self.stopped_error(stop.reason) from None
            raise error
        finally:
            del error  # this frame is in the error's traceback: no cycle through it either

    def stopped_error(self, reason: str | None) -> ServiceError:
        """The error for a job that stopped early for ``reason``."""
        if reason == "timeout":
            return ServiceError(
                503,
                f"the run exceeded the {self.timeout_seconds:g} s job time limit; shorten duration or "
                "raise control_period",
                code="job_timeout",
                headers={"Retry-After": self.retry_after},
            )
        if reason == "disconnected":  # nobody reads this answer, but the metrics record it
            return ServiceError(503, "client disconnected; the run was cancelled", code="client_disconnected")
        return ServiceError(503, "server is shutting down; the run was cancelled", code="shutting_down",
                            headers={"Retry-After": self.retry_after})


def _caught(job: Callable[[Callable[[], bool]], Any], should_stop: Callable[[], bool]) -> tuple[Any, Exception | None]:
    """``job(should_stop)`` as ``(result, None)``, or ``(None, error)`` when it raised.

    Raised through anyio's future instead, the error would sit in a reference cycle (its traceback
    holds the frame awaiting the future, which holds the error) and keep every frame of the run
    alive, an aborted simulation's arrays with them (tens of MB), until a full garbage collection;
    a flood of aborted runs then grows the process by hundreds of MB.
    """
    try:
        return job(should_stop), None
    except Exception as exc:
        return None, exc


async def _watch_disconnect(request: Request, flag: threading.Event) -> None:
    """Set ``flag`` when the client goes away. The route has read the body already, so the next
    message is the disconnect: waiting for it (instead of polling) stops the run of a client that
    reset its connection at its next step, not a quarter of a second later."""
    while (await request.receive())["type"] != "http.disconnect":
        pass
    flag.set()
