"""Queued jobs on the wire: the status of a job of ``POST /v1/simulate/jobs``,
``POST /v1/compare/jobs`` or ``POST /v1/sweeps``, as ``GET /v1/jobs/{id}`` answers it."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field

from .common import WireModel

JobState = Literal["queued", "running", "done", "failed", "cancelled"]
JobKindName = Literal["simulate", "compare", "sweep", "plan"]


class JobLinks(WireModel):
    self: str = Field(description="This job's status.")
    sweep: str | None = Field(None, description="A sweep's own status, rows and plots (sweeps only).")
    plan: str | None = Field(None, description="The plan, once done: GET /v1/plan/{id} (plans only).")


class JobStatus(WireModel):
    id: str
    kind: JobKindName = Field(description="What the job runs: the route it was submitted to.")
    state: JobState = Field(description="queued -> running -> done | failed | cancelled.")
    progress: float = Field(ge=0.0, le=1.0, description="Share of the work done, 0-1 (1 once done).")
    created: float = Field(description="Unix time, s.")
    started: float | None = None
    finished: float | None = None
    error: str | None = Field(None, description="Why the job failed.")
    result: dict[str, Any] | None = Field(
        None,
        description="Once done: the body the synchronous route answers (SimulateResponse for 'simulate', "
        "CompareResponse for 'compare', PlanResponse for 'plan'); for a sweep, its statistics (also once cancelled).",
    )
    links: JobLinks


__all__ = ["JobLinks", "JobState", "JobStatus"]
