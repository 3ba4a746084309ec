"""/v1/sweeps: create a sweep (202 + Location), follow it, read its rows and plots, cancel it.

Thin: validation is the spec's schema plus :meth:`service.sweeps.SweepManager.create` (limits,
queue room, parameter blocks, then grid points in its own bounded threads); the work runs in the
manager's driver threads and worker processes, never on the event loop. The other endpoints are
plain functions (FastAPI runs them in its thread pool), because they read SQLite and build
tables; no spec check ever holds one of those threads. With API keys configured, a sweep is
visible only to the key that created it (404 for any other).
"""

from __future__ import annotations

import io
from typing import Literal

from fastapi import APIRouter, Query, Request
from starlette.responses import Response

from schemas.sweeps import SweepRow, SweepSpec, SweepStatus
from solvers.sweep import STATISTIC_METRICS

from ..body import json_body, parse_body
from ..extras import require
from ..problems import ServiceError, problem_responses
from ..responses import json_response
from ..security import key_identity
from ..sweeps import rows_csv, rows_parquet, status_of

router = APIRouter(prefix="/v1/sweeps", tags=["sweeps"], responses=problem_responses(400, 401, 404, 413, 415, 422, 429, 503))


def _status(request: Request, job, status_code: int = 200) -> Response:
    # Links from the configured public base URL (or relative): never from the request's Host header.
    status = status_of(job, request.app.state.job_queue.base_url)
    headers = {"Location": f"/v1/sweeps/{job.id}"} if status_code == 202 else None
    return json_response(status, status_code=status_code, headers=headers)


@router.post("", status_code=202, response_model=SweepStatus, summary="Start a sweep: variants x grid x random goals",
             responses=problem_responses(429),  # 429: max_queued_jobs sweeps wait already, or the checks are busy
             openapi_extra=json_body(SweepSpec))
async def create_sweep(request: Request) -> Response:
    spec = await parse_body(request, SweepSpec)
    return _status(request, await request.app.state.sweeps.create(spec, key_identity(request)), 202)


@router.get("/{sweep_id}", response_model=SweepStatus, summary="State, progress, ETA; statistics once done")
def get_sweep(sweep_id: str, request: Request) -> Response:
    return _status(request, request.app.state.sweeps.get(sweep_id, key_identity(request)))


@router.delete("/{sweep_id}", response_model=SweepStatus, summary="Cancel a sweep (finished runs are kept)")
def cancel_sweep(sweep_id: str, request: Request) -> Response:
    return _status(request, request.app.state.sweeps.cancel(sweep_id, key_identity(request)))


@router.get(
    "/{sweep_id}/rows",
    response_model=list[SweepRow],
    summary="The finished rows, in run order: JSON (default), CSV or Parquet",
    # 501: Parquet on a server without the parquet extra (pyarrow)
    responses={200: {"content": {"text/csv": {}, "application/vnd.apache.parquet": {}}}, **problem_responses(501)},
)
def sweep_rows(
    sweep_id: str,
    request: Request,
    format: Literal["json", "csv", "parquet"] = Query("json", description="json | csv | parquet"),
) -> Response:
    manager = request.app.state.sweeps
    manager.get(sweep_id, key_identity(request))
    if format == "parquet":
        require("parquet", field="format")
    rows = manager.store.rows(sweep_id)
    if format == "json":
        return json_response(rows)
    disposition = {"Content-Disposition": f'attachment; filename="sweep-{sweep_id}.{format}"'}
    if format == "csv":
        return Response(rows_csv(rows), media_type="text/csv", headers=disposition)
    return Response(rows_parquet(rows), media_type="application/vnd.apache.parquet", headers=disposition)


@router.get(
    "/{sweep_id}/plots/{metric}.png",
    summary="ECDF of one metric per variant over the finished runs",
    # 501: a server without the plots extra (matplotlib)
    responses={200: {"content": {"image/png": {}}}, **problem_responses(501)},
)
def sweep_plot(sweep_id: str, metric: str, request: Request) -> Response:
    if metric not in STATISTIC_METRICS:
        raise ServiceError(404, f"no plot {metric!r}; one of {', '.join(STATISTIC_METRICS)}", field="metric",
                           code="unknown_metric")
    manager = request.app.state.sweeps
    job = manager.get(sweep_id, key_identity(request))
    require("plots")
    from ..sweep_plots import plot_metric  # matplotlib only when drawing

    out = io.BytesIO()
    labels = SweepSpec.model_validate(job.spec).labels()
    plot_metric(manager.store.rows(sweep_id), labels, metric, out)
    return Response(out.getvalue(), media_type="image/png")
