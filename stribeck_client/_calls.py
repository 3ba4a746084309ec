"""What the two clients share: every endpoint as a :class:`Call` (method, path, body, how to read
the answer), the retry policy, and the reading of answers into the wire models.

:class:`Endpoints` defines each API method once; it hands its :class:`Call` to ``_call``, which
the synchronous client runs at once and the asynchronous one returns as a coroutine, so
``client.resolve(...)`` and ``await async_client.resolve(...)`` are one definition.
"""

from __future__ import annotations

import email.utils
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar

import httpx
from pydantic import BaseModel, RootModel, TypeAdapter

from schemas.jobs import JobStatus
from schemas.kinematics import KinematicsResponse
from schemas.resolve import BatchResponse, ResolveResponse
from schemas.robots import RobotInfo, RobotList
from schemas.simulation import CompareResponse, SimulateResponse
from schemas.sweeps import SweepRow, SweepStatus

from .errors import StribeckError

T = TypeVar("T")

DEFAULT_URL = "http://127.0.0.1:8000"
#: Per request: 10 s to connect, write and get a pool slot; 180 s to read, enough for a
#: synchronous simulation at the server's default 120 s time limit.
DEFAULT_TIMEOUT = httpx.Timeout(10.0, read=180.0)
FINAL_STATES = ("done", "failed", "cancelled")

#: The body each job kind's result is (what the synchronous route answers).
RESULT_MODELS: dict[str, type[BaseModel]] = {"simulate": SimulateResponse, "compare": CompareResponse}


@dataclass(frozen=True)
class Retry:
    """Retries of answers 429 and 503 (the server busy or at a bound), bounded.

    A retry waits the server's ``Retry-After`` when it sent one (seconds or an HTTP date), else
    ``backoff * 2**attempt``; never longer than ``max_wait`` s. After ``attempts`` tries the last
    answer's error is raised. A 503 for a run over the server's time limit is not retried: the same
    run would hit the same limit.
    """

    attempts: int = 4
    backoff: float = 0.5
    max_wait: float = 30.0
    statuses: tuple[int, ...] = (429, 503)

    def delay(self, response: httpx.Response, attempt: int) -> float | None:
        """Seconds to wait before trying again after ``response`` (try ``attempt``, from 0), or None."""
        if response.status_code not in self.statuses or attempt + 1 >= self.attempts:
            return None
        if response.status_code == 503 and b'"job_timeout"' in response.content:
            return None
        after = retry_after(response)
        wait = after if after is not None else self.backoff * 2 ** attempt
        return min(max(wait, 0.0), self.max_wait)


NO_RETRY = Retry(attempts=1)


def retry_after(response: httpx.Response) -> float | None:
    """``Retry-After`` in seconds (RFC 9110: delay-seconds or an HTTP date), or None."""
    value = response.headers.get("retry-after")
    if value is None:
        return None
    value = value.strip()
    if value.isdigit():
        return float(value)
    try:
        when = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None
    return max(0.0, when.timestamp() - time.time())


def reader(model: Any) -> Callable[[httpx.Response], Any]:
    """Read a 2xx answer's JSON as ``model`` (a wire model or any type pydantic validates)."""
    adapter = TypeAdapter(model)
    return lambda response: adapter.validate_json(response.content)


def raw(response: httpx.Response) -> bytes:
    return response.content


@dataclass(frozen=True)
class Call:
    method: str
    path: str
    read: Callable[[httpx.Response], Any]
    json: Any = None
    params: Mapping[str, Any] = field(default_factory=dict)
    timeout: Any = None  # None: the client's timeout


def answer(call: Call, response: httpx.Response) -> Any:
    """The call's result, or :class:`StribeckError` with the problem details of an error answer."""
    if response.is_success:
        return call.read(response)
    raise StribeckError.from_response(response, retry_after(response))


def body_of(request: Any, fields: Mapping[str, Any]) -> Any:
    """A request body from a wire model (what it was given, by wire names), a dict, and/or keyword
    fields (which override the dict's). The server validates it; nothing is checked here."""
    if isinstance(request, BaseModel):
        if fields:
            raise TypeError("give a wire model or keyword fields, not both")
        if isinstance(request, RootModel):
            request = request.root
        return request.model_dump(mode="json", by_alias=True, exclude_unset=True)
    body = dict(request or {})
    body.update(fields)
    return body


def job_result(status: JobStatus) -> Any:
    """A done job's result as its wire model (SimulateResponse, CompareResponse; a sweep's dict)."""
    model = RESULT_MODELS.get(status.kind)
    return model.model_validate(status.result, strict=False) if model is not None else status.result


def finished(status: JobStatus | SweepStatus) -> bool:
    """Whether a job or sweep has finished; raises :class:`StribeckError` when it failed or was cancelled."""
    if status.state not in FINAL_STATES:
        return False
    if status.state != "done":
        noun = "sweep" if isinstance(status, SweepStatus) else "job"
        raise StribeckError(None, f"{noun} {status.state}", status.error or f"{noun} {status.id} was {status.state}",
                            job=status)
    return True


def _id(job: Any) -> str:
    return job if isinstance(job, str) else job.id


def _params(**values: Any) -> dict[str, Any]:
    return {name: value for name, value in values.items() if value is not None}


class Endpoints:
    """Every endpoint of the API, once. ``_call`` runs a :class:`Call` (the subclasses)."""

    def _call(self, call: Call) -> Any:
        raise NotImplementedError

    # --- resolve and kinematics --------------------------------------------------------------

    def resolve(self, request: Any = None, /, **fields: Any) -> ResolveResponse:
        """``POST /v1/resolve``: joint rates for one state and twist. ``request`` is a
        :class:`schemas.resolve.ResolveRequest` (or its dict); keyword fields add to it:
        ``client.resolve(resolver="qp", q=q, dq=dq, twist=twist)``."""
        return self._call(Call("POST", "/v1/resolve", reader(ResolveResponse), body_of(request, fields)))

    def resolve_batch(self, requests: list[Any]) -> BatchResponse:
        """``POST /v1/resolve/batch``: many states in one round trip, answered in order."""
        body = {"requests": [body_of(r, {}) for r in requests]}
        return self._call(Call("POST", "/v1/resolve/batch", reader(BatchResponse), body))

    def kinematics(self, request: Any = None, /, **fields: Any) -> KinematicsResponse:
        """``POST /v1/kinematics``: end-effector pose and the Jacobians J*, J_m, J_bm at one state."""
        return self._call(Call("POST", "/v1/kinematics", reader(KinematicsResponse), body_of(request, fields)))

    def robots(self) -> RobotList:
        """``GET /v1/robots``."""
        return self._call(Call("GET", "/v1/robots", reader(RobotList)))

    def robot(self, name: str) -> RobotInfo:
        """``GET /v1/robots/{name}``."""
        return self._call(Call("GET", f"/v1/robots/{name}", reader(RobotInfo)))

    # --- simulations, synchronous and queued -------------------------------------------------

    def simulate(self, request: Any = None, /, *, max_points: int | None = None, timeout: Any = None,
                 **fields: Any) -> SimulateResponse:
        """``POST /v1/simulate`` (JSON): one run of the simulator, its summary and series."""
        return self._call(Call("POST", "/v1/simulate", reader(SimulateResponse), body_of(request, fields),
                               _params(format="json", max_points=max_points), timeout))

    def compare(self, request: Any = None, /, *, timeout: Any = None, **fields: Any) -> CompareResponse:
        """``POST /v1/compare`` (JSON): one scenario with several resolvers, summaries in order."""
        return self._call(Call("POST", "/v1/compare", reader(CompareResponse), body_of(request, fields),
                               _params(format="json"), timeout))

    def submit_simulate(self, request: Any = None, /, *, max_points: int | None = None, **fields: Any) -> JobStatus:
        """``POST /v1/simulate/jobs``: queue a simulation; :meth:`wait_job` gives its answer."""
        return self._call(Call("POST", "/v1/simulate/jobs", reader(JobStatus), body_of(request, fields),
                               _params(max_points=max_points)))

    def submit_compare(self, request: Any = None, /, **fields: Any) -> JobStatus:
        """``POST /v1/compare/jobs``: queue a compare; :meth:`wait_job` gives its answer."""
        return self._call(Call("POST", "/v1/compare/jobs", reader(JobStatus), body_of(request, fields)))

    def job(self, job: Any) -> JobStatus:
        """``GET /v1/jobs/{id}`` (``job``: an id or a status)."""
        return self._call(Call("GET", f"/v1/jobs/{_id(job)}", reader(JobStatus)))

    def cancel_job(self, job: Any) -> JobStatus:
        """``DELETE /v1/jobs/{id}``: cancel (a running job stops at its next control step)."""
        return self._call(Call("DELETE", f"/v1/jobs/{_id(job)}", reader(JobStatus)))

    # --- sweeps ------------------------------------------------------------------------------

    def create_sweep(self, spec: Any = None, /, **fields: Any) -> SweepStatus:
        """``POST /v1/sweeps``: start a sweep (:class:`schemas.sweeps.SweepSpec` or its dict)."""
        return self._call(Call("POST", "/v1/sweeps", reader(SweepStatus), body_of(spec, fields)))

    def sweep(self, sweep: Any) -> SweepStatus:
        """``GET /v1/sweeps/{id}``: state, progress and, once done, the paired statistics."""
        return self._call(Call("GET", f"/v1/sweeps/{_id(sweep)}", reader(SweepStatus)))

    def cancel_sweep(self, sweep: Any) -> SweepStatus:
        """``DELETE /v1/sweeps/{id}`` (finished runs are kept)."""
        return self._call(Call("DELETE", f"/v1/sweeps/{_id(sweep)}", reader(SweepStatus)))

    def sweep_rows(self, sweep: Any) -> list[SweepRow]:
        """``GET /v1/sweeps/{id}/rows``: the finished rows, in run order."""
        return self._call(Call("GET", f"/v1/sweeps/{_id(sweep)}/rows", reader(list[SweepRow]), params={"format": "json"}))

    def sweep_rows_file(self, sweep: Any, format: str = "parquet") -> bytes:
        """The rows as a file's bytes: ``csv`` or ``parquet``."""
        return self._call(Call("GET", f"/v1/sweeps/{_id(sweep)}/rows", raw, params={"format": format}))

    # --- health ------------------------------------------------------------------------------

    def health(self) -> dict[str, Any]:
        """``GET /healthz``."""
        return self._call(Call("GET", "/healthz", reader(dict[str, Any])))

    def ready(self) -> dict[str, Any]:
        """``GET /readyz`` (503 while not ready raises)."""
        return self._call(Call("GET", "/readyz", reader(dict[str, Any])))


def headers_for(api_key: str | None, extra: Mapping[str, str] | None) -> dict[str, str]:
    headers = {"Accept": "application/json", "User-Agent": "stribeck-client"}
    if api_key:
        headers["Authorization"] = f"Bearer {api_key}"
    headers.update(extra or {})
    return headers

