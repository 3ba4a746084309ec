"""Error bodies: RFC 9457 problem details, used for every 4xx and 5xx the API returns.

``errors`` lists each offending field with a JSON-path-like name (``q[3]``, ``base.orientation``,
``requests[2].twist``) and what is wrong with it.
"""

from __future__ import annotations

from pydantic import BaseModel, Field

PROBLEM_MEDIA_TYPE = "application/problem+json"


class FieldError(BaseModel):
    field: str = Field(description="Offending field, e.g. 'q[3]' or 'base.orientation'; '' for the whole body.")
    message: str = Field(description="What is wrong with it.")
    type: str = Field(description="Machine-readable error kind (pydantic's error type, or a service code).")


class Problem(BaseModel):
    type: str = Field("about:blank", description="Problem type URI reference.")
    title: str = Field(description="Short summary of the problem type (the HTTP reason phrase).")
    status: int = Field(description="HTTP status code.")
    detail: str = Field(description="Human-readable explanation naming the field(s) and the problem.")
    instance: str | None = Field(None, description="Request path.")
    errors: list[FieldError] = Field(default_factory=list, description="One entry per offending field.")
