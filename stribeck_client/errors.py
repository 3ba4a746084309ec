"""The client's one exception type: everything that goes wrong in a call raises :class:`StribeckError`."""

from __future__ import annotations

from typing import Any

import httpx

from schemas.problems import PROBLEM_MEDIA_TYPE, FieldError, Problem


class StribeckError(Exception):
    """A call that did not give its answer, with the server's problem details when it sent them.

    Attributes:
        status: the HTTP status (422, 429, ...), or None when there was no HTTP answer (the
            connection failed, a job failed or was cancelled, waiting for it timed out).
        title: the short summary (the HTTP reason phrase for a server error).
        detail: what went wrong, naming the field(s).
        errors: one :class:`schemas.problems.FieldError` (``field``, ``message``, ``type``) per
            offending field, as the server listed them.
        instance: the request path the server answered for.
        retry_after: the server's ``Retry-After``, in seconds, when it sent one.
        job: the final status of a job that failed or was cancelled (see ``Client.wait_job``).
    """

    def __init__(self, status: int | None, title: str, detail: str, errors: list[FieldError] | None = None,
                 instance: str | None = None, retry_after: float | None = None, job: Any = None):
        super().__init__(f"{status} {title}: {detail}" if status is not None else f"{title}: {detail}")
        self.status = status
        self.title = title
        self.detail = detail
        self.errors = list(errors or [])
        self.instance = instance
        self.retry_after = retry_after
        self.job = job

    @property
    def fields(self) -> list[str]:
        """The offending fields' names (``q[3]``, ``resolvers[0].resolver``), in the server's order."""
        return [error.field for error in self.errors]

    @classmethod
    def from_response(cls, response: httpx.Response, retry_after: float | None = None) -> StribeckError:
        """The problem details of an error answer (or its status and text when it has none)."""
        media = response.headers.get("content-type", "").split(";")[0].strip()
        if media in (PROBLEM_MEDIA_TYPE, "application/json"):
            try:
                problem = Problem.model_validate_json(response.content)
            except ValueError:
                problem = None
            if problem is not None:
                return cls(problem.status, problem.title, problem.detail, problem.errors, problem.instance, retry_after)
        return cls(response.status_code, response.reason_phrase, response.text[:500] or response.reason_phrase,
                   instance=response.request.url.path, retry_after=retry_after)

    @classmethod
    def from_transport(cls, exc: httpx.HTTPError) -> StribeckError:
        kind = "timeout" if isinstance(exc, httpx.TimeoutException) else "transport error"
        return cls(None, kind, f"{type(exc).__name__}: {exc}")
