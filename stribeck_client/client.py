"""The synchronous :class:`Client` and the asynchronous :class:`AsyncClient`, over httpx.

Both have every method of :class:`stribeck_client._calls.Endpoints` (``resolve``, ``simulate``,
``submit_compare``, ``create_sweep``, ...), plus ``wait_job``, ``wait_sweep`` and ``stream`` (a
WebSocket session, :mod:`stribeck_client.stream`); the async one's methods are awaited. Answers are the project's wire models (:mod:`schemas`); any failure raises
:class:`stribeck_client.StribeckError`.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable, Mapping
from typing import Any

import httpx

from schemas.jobs import JobStatus
from schemas.sweeps import SweepStatus

from ._calls import DEFAULT_TIMEOUT, DEFAULT_URL, Call, Endpoints, Retry, answer, finished, headers_for, job_result
from .errors import StribeckError
from .stream import AsyncStream, Stream

Progress = Callable[[Any], None]


class _Deadline:
    def __init__(self, what: str, timeout: float | None):
        self.what = what
        self.timeout = timeout
        self.end = None if timeout is None else time.monotonic() + timeout

    def check(self, status) -> None:
        if self.end is not None and time.monotonic() >= self.end:
            raise StribeckError(None, "timeout", f"{self.what} {status.id} still {status.state} after {self.timeout:g} s "
                                "(it goes on on the server; cancel it or wait again)", job=status)


def _auth_headers(http) -> dict[str, str]:
    """The headers the upgrade request carries: the client's own (its API key among them)."""
    return {name: value for name, value in http.headers.items()
            if name.lower() not in ("accept", "accept-encoding", "connection", "user-agent")}


def _timeout_of(call: Call):
    return call.timeout if call.timeout is not None else httpx.USE_CLIENT_DEFAULT


class Client(Endpoints):
    """A synchronous client of one stribeck server.

    Args:
        base_url: the server, e.g. ``http://127.0.0.1:8000``.
        api_key: sent as ``Authorization: Bearer <key>`` when the server has keys.
        timeout: per request, seconds or an :class:`httpx.Timeout` (default 10 s, 180 s to read);
            the simulate and compare methods take their own ``timeout=`` too.
        retry: how answers 429 and 503 are retried (:class:`Retry`; ``Retry(attempts=1)``: never).
        headers: more headers for every request.
        transport: an httpx transport (tests pass ``httpx.MockTransport``).

    Use it as a context manager, or call :meth:`close`: it keeps one connection pool.
    """

    def __init__(self, base_url: str = DEFAULT_URL, *, api_key: str | None = None, timeout: Any = DEFAULT_TIMEOUT,
                 retry: Retry = Retry(), headers: Mapping[str, str] | None = None,
                 transport: httpx.BaseTransport | None = None):
        self.retry = retry
        self._http = httpx.Client(base_url=base_url, headers=headers_for(api_key, headers), timeout=timeout,
                                  transport=transport)

    def _call(self, call: Call) -> Any:
        attempt = 0
        while True:
            try:
                response = self._http.request(call.method, call.path, json=call.json, params=call.params,
                                              timeout=_timeout_of(call))
            except httpx.HTTPError as exc:
                raise StribeckError.from_transport(exc) from exc
            delay = self.retry.delay(response, attempt)
            if delay is None:
                return answer(call, response)
            attempt += 1
            time.sleep(delay)

    def _wait(self, fetch, status, deadline: _Deadline, poll: float, on_progress: Progress | None):
        while not finished(status):
            if on_progress is not None:
                on_progress(status)
            deadline.check(status)
            time.sleep(poll)
            status = fetch(status.id)
        return status

    def wait_job(self, job: JobStatus | str, *, timeout: float | None = None, poll: float = 0.5,
                 on_progress: Progress | None = None) -> Any:
        """Poll a job until it finishes and return its result: the wire model the synchronous route
        answers (SimulateResponse, CompareResponse). Raises :class:`StribeckError` when the job
        failed, was cancelled, or is still going after ``timeout`` s. ``on_progress(status)`` is
        called at each poll."""
        status = job if isinstance(job, JobStatus) else self.job(job)
        return job_result(self._wait(self.job, status, _Deadline("job", timeout), poll, on_progress))

    def wait_sweep(self, sweep: SweepStatus | str, *, timeout: float | None = None, poll: float = 1.0,
                   on_progress: Progress | None = None) -> SweepStatus:
        """Poll a sweep until it is done and return its final status (with its statistics)."""
        status = sweep if isinstance(sweep, SweepStatus) else self.sweep(sweep)
        return self._wait(self.sweep, status, _Deadline("sweep", timeout), poll, on_progress)

    def stream(self, opening: Mapping[str, Any] | None = None, /, *, open_timeout: float = 10.0,
               **fields: Any) -> Stream:
        """A streaming session on ``/v1/stream`` (:class:`stribeck_client.stream.Stream`): the
        opening frame is ``opening`` and/or ``fields`` (``resolver``, its block, ``robot``,
        ``control_period``, ``stribeck_velocity``, ``limits``); use it as a context manager."""
        return Stream(str(self._http.base_url), {**(opening or {}), **fields}, _auth_headers(self._http),
                      open_timeout)

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncClient(Endpoints):
    """The asynchronous client (asyncio): the same methods and arguments as :class:`Client`, awaited.
    Use it as ``async with AsyncClient(...) as client:``, or await :meth:`aclose`."""

    def __init__(self, base_url: str = DEFAULT_URL, *, api_key: str | None = None, timeout: Any = DEFAULT_TIMEOUT,
                 retry: Retry = Retry(), headers: Mapping[str, str] | None = None,
                 transport: httpx.AsyncBaseTransport | None = None):
        self.retry = retry
        self._http = httpx.AsyncClient(base_url=base_url, headers=headers_for(api_key, headers), timeout=timeout,
                                       transport=transport)

    async def _call(self, call: Call) -> Any:
        attempt = 0
        while True:
            try:
                response = await self._http.request(call.method, call.path, json=call.json, params=call.params,
                                                    timeout=_timeout_of(call))
            except httpx.HTTPError as exc:
                raise StribeckError.from_transport(exc) from exc
            delay = self.retry.delay(response, attempt)
            if delay is None:
                return answer(call, response)
            attempt += 1
            await asyncio.sleep(delay)

    async def _wait(self, fetch, status, deadline: _Deadline, poll: float, on_progress: Progress | None):
        while not finished(status):
            if on_progress is not None:
                on_progress(status)
            deadline.check(status)
            await asyncio.sleep(poll)
            status = await fetch(status.id)
        return status

    async def wait_job(self, job: JobStatus | str, *, timeout: float | None = None, poll: float = 0.5,
                       on_progress: Progress | None = None) -> Any:
        """As :meth:`Client.wait_job`."""
        status = job if isinstance(job, JobStatus) else await self.job(job)
        return job_result(await self._wait(self.job, status, _Deadline("job", timeout), poll, on_progress))

    async def wait_sweep(self, sweep: SweepStatus | str, *, timeout: float | None = None, poll: float = 1.0,
                         on_progress: Progress | None = None) -> SweepStatus:
        """As :meth:`Client.wait_sweep`."""
        status = sweep if isinstance(sweep, SweepStatus) else await self.sweep(sweep)
        return await self._wait(self.sweep, status, _Deadline("sweep", timeout), poll, on_progress)

    def stream(self, opening: Mapping[str, Any] | None = None, /, *, open_timeout: float = 10.0,
               **fields: Any) -> AsyncStream:
        """As :meth:`Client.stream`: ``async with client.stream(resolver="qp") as stream: ...``."""
        return AsyncStream(str(self._http.base_url), {**(opening or {}), **fields}, _auth_headers(self._http),
                           open_timeout)

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.aclose()
