"""Runs of /v1/simulate and /v1/compare, the application side: a request becomes a checked run,
and the run's result becomes the body of the answer.

One checked run serves both forms of each route: the synchronous one runs it in the request pool
(:class:`service.jobs.JobPool`) and answers at once; the queued one (``POST /v1/simulate/jobs``,
``POST /v1/compare/jobs``) checks the same request up front (422 naming the field before any job
exists), stores the request as a job of :class:`service.job_queue.JobQueue`, and runs it later in
a driver thread: the job's ``result`` is the body the synchronous form would have answered.

A queued run is not held to ``job_timeout_seconds`` (that limit keeps a request from being held
open; nobody waits on a job's connection), only to the size limits every run has. It is
cancelled through its job (checked between control steps) and goes back to the queue when the
server shuts down, to start again after the restart.
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import orjson

from schemas.simulation import CompareRequest, SimulateRequest
from solvers.simulation import ScenarioError, SimulationCancelled, compare, simulate

from .body import reject_control_characters
from .job_queue import JobContext, JobKind, JobQueue
from .job_store import Job, JobStore
from .joint_limits import request_limits
from .plan_limits import check_followers
from .problems import ServiceError
from .translate import compare_labels, resolver_for, scenario_for, scenario_problem

#: Default ``max_points`` of a simulate answer (the synchronous route's query default).
DEFAULT_MAX_POINTS = 2000
#: How often a queued run reads its job's cancel flag and writes its progress, at most, s: each is
#: a store transaction of a few ms on a busy disk, against ~10 us per control step (written at
#: every progress report, 100 per run, they made a 0.3 s run take 2.5 s).
STORE_PERIOD_SECONDS = 0.25

Progress = Callable[[float], None]


def check_size(settings, scenario) -> None:
    limit = settings.max_simulation_steps
    if scenario.steps > limit:
        raise ServiceError(
            422, f"duration / control_period = {scenario.steps} steps exceeds this server's limit of {limit}",
            field="control_period", code="run_too_large",
        )


def _check_points(settings, scenario, max_points: int, runs: int = 1) -> None:
    """422 when the JSON/CSV series would keep more samples than ``max_series_points``.

    The series is built in memory (~1.5 kB of JSON per sample, ~10x that at peak), so what is bounded
    is the number of samples kept: min(max_points, steps + 1) per run, summed over the ``runs`` of a
    compare. A short run asked for a large max_points keeps only its own samples and is not refused.
    """
    limit = settings.max_series_points
    kept = min(max_points, scenario.steps + 1)
    if kept * runs > limit:
        of = "this run" if runs == 1 else f"each of the {runs} runs"
        raise ServiceError(
            422, f"max_points = {max_points} would keep {kept} samples of {of}, "
            f"above this server's limit of {limit}", field="max_points", code="too_many_points",
        )


@dataclass(frozen=True)
class SimulateRun:
    """One checked ``/v1/simulate`` request; calling it runs the simulation and builds the answer:
    the JSON body (a dict), or CSV or PNG bytes."""

    model: Any
    scenario: Any
    resolver: Any
    resolver_name: str
    format: str
    max_points: int
    limits: Any = None  # the robot's joint limits, tightened by the request's (None: the robot's)

    def __call__(self, should_stop: Callable[[], bool], progress: Progress | None = None):
        try:
            result = simulate(self.model, self.scenario, self.resolver, should_stop=should_stop, progress=progress,
                              limits=self.limits)
        except ScenarioError as exc:
            raise scenario_problem(exc) from None
        if self.format == "png":
            out = io.BytesIO()
            from .plots import plot_run  # matplotlib costs ~0.4 s at start-up

            plot_run(result, out)
            return out.getvalue()
        if self.format == "csv":
            out = io.StringIO()
            result.decimate(self.max_points).to_csv(out)
            return out.getvalue().encode()
        return result.to_json_dict(self.max_points)


def prepare_simulate(app_state, body, format: str = "json", max_points: int = DEFAULT_MAX_POINTS) -> SimulateRun:
    """``body`` (a validated :class:`SimulateRequest` variant) checked into a run (422 naming the field)."""
    model = app_state.robots.get(body.robot)
    scenario = scenario_for(model, body)
    check_size(app_state.settings, scenario)
    if format != "png":  # a figure is drawn from the full series and ignores max_points
        _check_points(app_state.settings, scenario, max_points)
    limits = request_limits(model, body.limits)
    resolver = resolver_for(body)
    check_followers(app_state.settings, scenario, [resolver], [""])
    return SimulateRun(model, scenario, resolver, body.resolver, format, max_points, limits)


@dataclass(frozen=True)
class CompareRun:
    """One checked ``/v1/compare`` request; calling it runs every resolver and builds the answer."""

    model: Any
    scenario: Any
    resolvers: list
    labels: list[str]
    format: str
    limits: Any = None  # as SimulateRun's

    def __call__(self, should_stop: Callable[[], bool], progress: Progress | None = None):
        results = compare(self.model, self.scenario, self.resolvers, should_stop=should_stop, progress=progress,
                          limits=self.limits)
        if self.format == "png":
            out = io.BytesIO()
            from .plots import plot_compare  # lazy, as above

            plot_compare(results, out, labels=self.labels)
            return out.getvalue()
        return {
            "scenario": self.scenario.to_dict(),
            "results": [self._entry(label, r) for label, r in zip(self.labels, results)],
        }

    def _entry(self, label: str, result) -> dict[str, Any]:
        return {"label": label, "resolver": result.resolver, "summary": result.summary,
                "joint_units": list(result.joint_units)}


@dataclass(frozen=True)
class CompareSeriesRun(CompareRun):
    """A compare whose JSON results also carry each run's ``joint_names`` and ``series`` (as
    ``/v1/simulate`` gives them), decimated to about ``series_points`` samples: ``?series=true``,
    what the /ui dashboard plots."""

    series_points: int = DEFAULT_MAX_POINTS

    def _entry(self, label: str, result) -> dict[str, Any]:
        run = result.to_json_dict(self.series_points)
        return {**super()._entry(label, result), "joint_names": run["joint_names"], "series": run["series"]}


#: The ``series`` and ``max_points`` query parameters of ``/v1/compare`` and ``/v1/compare/jobs``.
COMPARE_SERIES_DESCRIPTION = "JSON: add each run's joint_names and series (as /v1/simulate gives them) to its result."
COMPARE_MAX_POINTS_DESCRIPTION = (
    "With series: each run's series decimated to about this many samples. 422 when all the runs together "
    "would keep more than the server's STRIBECK_MAX_SERIES_POINTS."
)


def with_series(app_state, run: CompareRun, series_points: int | None) -> CompareRun:
    """``run`` answering each run's series too (422 naming ``max_points`` when all of them would keep
    too many samples); ``run`` itself when ``series_points`` is None or the answer is a figure."""
    if series_points is None or run.format != "json":
        return run
    _check_points(app_state.settings, run.scenario, series_points, runs=len(run.resolvers))
    return CompareSeriesRun(**{f.name: getattr(run, f.name) for f in fields(run)}, series_points=series_points)


def prepare_compare(app_state, body: CompareRequest, format: str = "json") -> CompareRun:
    """``body`` checked into a run (422 naming the field)."""
    limit = app_state.settings.max_compare_resolvers
    if len(body.resolvers) > limit:
        raise ServiceError(422, f"at most {limit} resolvers per compare on this server", field="resolvers",
                           code="too_many_resolvers")
    for i, entry in enumerate(body.resolvers):
        if entry.label is not None:
            reject_control_characters(entry.label, f"resolvers[{i}].label")
    model = app_state.robots.get(body.robot)
    scenario = scenario_for(model, body)
    check_size(app_state.settings, scenario)
    resolvers = [resolver_for(entry, f"resolvers[{i}].") for i, entry in enumerate(body.resolvers)]
    check_followers(app_state.settings, scenario, resolvers, [f"resolvers[{i}]." for i in range(len(resolvers))])
    limits = request_limits(model, body.limits)
    return CompareRun(model, scenario, resolvers, compare_labels(body.resolvers), format, limits)


class SimulationJobs:
    """The ``simulate`` and ``compare`` kinds of the server's job queue.

    A job's spec is the request body as the client sent it (and ``max_points``), validated and
    checked again when the job runs, exactly as the synchronous route does."""

    def __init__(self, app_state, queue: JobQueue):
        self.app_state = app_state
        self.queue = queue
        queue.register(JobKind("simulate", "simulation", self._run))
        queue.register(JobKind("compare", "simulation", self._run))

    def submit_simulate(self, body, raw_body: bytes, max_points: int, owner_key: str | None = None) -> Job:
        """Queue ``body`` (validated from ``raw_body``) for ``owner_key`` once every check of a run has
        passed: the queue's room first, the run's own checks after."""
        self.queue.ensure_room("simulate")
        prepare_simulate(self.app_state, body, "json", max_points)
        return self.queue.submit("simulate", {"body": json.loads(raw_body), "max_points": max_points}, owner_key=owner_key)

    def submit_compare(self, body: CompareRequest, raw_body: bytes, series_points: int | None = None,
                       owner_key: str | None = None) -> Job:
        self.queue.ensure_room("compare")
        with_series(self.app_state, prepare_compare(self.app_state, body, "json"), series_points)
        spec = {"body": json.loads(raw_body), "series_points": series_points}
        return self.queue.submit("compare", spec, runs_total=len(body.resolvers), owner_key=owner_key)

    def _checked(self, job: Job):
        raw = json.dumps(job.spec["body"])
        if job.kind == "simulate":
            body = SimulateRequest.model_validate_json(raw).root
            return prepare_simulate(self.app_state, body, "json", job.spec.get("max_points", DEFAULT_MAX_POINTS))
        run = prepare_compare(self.app_state, CompareRequest.model_validate_json(raw), "json")
        return with_series(self.app_state, run, job.spec.get("series_points"))

    def _run(self, store: JobStore, job: Job, context: JobContext) -> None:
        try:
            run = self._checked(job)
        except (ServiceError, ValueError) as exc:  # a server restarted with other limits or robots
            store.finish(job.id, "failed", error=str(getattr(exc, "detail", exc)), owner=context.owner)
            return
        run_job(store, job, context, run)


def run_job(store: JobStore, job: Job, context: JobContext, run, answer: Callable[[Any], Any] = lambda result: result) -> None:
    """Run a checked ``run(should_stop, progress)`` as ``job`` and finish it: done with
    ``answer(result)``, failed with the problem, cancelled, or released back to the queue when the
    server is shutting down. The cancel flag and the progress are read and written at most every
    STORE_PERIOD_SECONDS."""
    last_poll, last_progress = [0.0], [time.monotonic()]
    cancelled = [False]

    def should_stop() -> bool:
        if context.stopping():
            return True
        now = time.monotonic()
        if now - last_poll[0] >= STORE_PERIOD_SECONDS:
            last_poll[0] = now
            cancelled[0] = store.cancel_requested(job.id)
        return cancelled[0]

    def progress(fraction: float) -> None:
        now = time.monotonic()
        if now - last_progress[0] >= STORE_PERIOD_SECONDS:
            last_progress[0] = now
            store.set_progress(job.id, fraction)

    try:
        result = run(should_stop, progress=progress)
    except SimulationCancelled:
        # Cancelled, or the server is stopping: the store decides which from the flag, in the
        # same update (a flag set while the run stopped for the shutdown still cancels it).
        store.release(job.id, context.owner)
        return
    except ServiceError as exc:
        store.finish(job.id, "failed", error=f"{exc.field}: {exc.detail}" if exc.field else exc.detail,
                     owner=context.owner)
        return
    # Through orjson as the synchronous answer goes (a non-finite detail becomes null there too),
    # so the stored result is that body exactly.
    store.finish(job.id, "done", result=orjson.loads(orjson.dumps(answer(result))), owner=context.owner)
