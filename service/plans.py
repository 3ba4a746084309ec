"""Plans over HTTP, the application side: a request becomes a checked plan run, a plan a stored answer.

``POST /v1/plan`` checks the request (422 naming the field), runs the planner
(:func:`solvers.planning.plan_manoeuvre`) in the request pool, stores the plan in the job store
(``DATA_DIR/jobs.sqlite``) as a finished job of kind ``plan`` and answers it with its id; ``POST
/v1/plan/jobs`` checks the same request and queues it as a job of kind ``plan`` (the simulation
lane), whose result is the same answer once done. Either way the plan survives a restart and
``GET /v1/plan/{plan_id}`` answers it (404 naming ``id`` when no plan has that id, 409 while its
job has not finished). A streaming session opened with ``"plan": "<plan_id>"`` follows a stored
plan (:mod:`service.streams`, :func:`stored_plan`).
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import orjson

from schemas.plans import PlanRequest
from solvers.planning import (
    Plan,
    PlanSettingsError,
    SearchSettings,
    plan_manoeuvre,
    plan_problem,
)
from solvers.resolvers import ParameterError, make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import ScenarioError

from .job_queue import JobContext, JobKind, JobQueue
from .job_store import Job, JobStore
from .joint_limits import request_limits
from .plan_limits import check_plan_work
from .problems import ServiceError
from .resolvers import block_of, parameters_of
from .simulation_runs import check_size, run_job
from .translate import scenario_for, scenario_problem

#: The job kind of plans, stored or queued.
KIND = "plan"
#: The search settings' field names on the wire (``search.<name>``); the others are the request's own.
_SEARCH_FIELDS = frozenset(field.name for field in fields(SearchSettings))


@dataclass(frozen=True)
class PlanRun:
    """One checked plan request; calling it plans and builds the answer body (without its id)."""

    robot: str
    model: Any
    scenario: Any
    settings: SearchSettings
    limits: Any
    max_acceleration: float

    def __call__(self, should_stop: Callable[[], bool], progress: Callable[[float], None] | None = None) -> dict:
        plan = plan_manoeuvre(self.model, self.scenario, max_acceleration=self.max_acceleration, limits=self.limits,
                              settings=self.settings, progress=progress, should_stop=should_stop)
        return {**plan.to_dict(), "robot": self.robot, "joint_names": list(self.model.joint_names)}


def prepare_plan(app_state, body: PlanRequest) -> PlanRun:
    """``body`` checked into a run: every 422 (naming the field) before any search."""
    model = app_state.robots.get(body.robot)
    scenario = scenario_for(model, body)
    check_size(app_state.settings, scenario)
    search = {} if body.search is None else body.search.model_dump()
    limits = request_limits(model, body.limits)
    try:
        settings = SearchSettings(**search)
        plan_problem(model, scenario, settings, body.max_acceleration, limits)
    except PlanSettingsError as exc:
        field = f"search.{exc.field}" if exc.field in _SEARCH_FIELDS else exc.field
        raise ServiceError(422, exc.message, field=field, code="invalid_plan") from None
    except ScenarioError as exc:
        raise scenario_problem(exc) from None
    check_plan_work(app_state.settings, scenario, settings, "search.beam_width")
    return PlanRun(body.robot, model, scenario, settings, limits, body.max_acceleration)


def _answer(plan_id: str, body: dict) -> dict:
    """The wire's plan (:class:`schemas.plans.PlanResponse`), through orjson as every answer goes."""
    return orjson.loads(orjson.dumps({"plan_id": plan_id, **body}))


class PlanJobs:
    """The ``plan`` kind of the server's job queue, and the store of finished plans."""

    def __init__(self, app_state, queue: JobQueue):
        self.app_state = app_state
        self.queue = queue
        queue.register(JobKind(KIND, "simulation", self._run))

    def store(self, raw_body: bytes, body: dict, owner_key: str | None = None) -> dict:
        """Store a plan made now (the synchronous route) for ``owner_key`` and return its answer, id
        included."""
        answer = _answer(uuid.uuid4().hex, body)
        self.queue.store.add_finished(KIND, {"body": json.loads(raw_body)}, answer, job_id=answer["plan_id"],
                                      owner_key=owner_key)
        return answer

    def submit(self, body: PlanRequest, raw_body: bytes, owner_key: str | None = None) -> Job:
        """Queue ``body`` (validated from ``raw_body``) for ``owner_key`` once every check of a plan
        has passed: the queue's room first, the plan's own checks after."""
        self.queue.ensure_room(KIND)
        prepare_plan(self.app_state, body)
        return self.queue.submit(KIND, {"body": json.loads(raw_body)}, owner_key=owner_key)

    def get(self, plan_id: str, owner_key: str | None = None) -> dict:
        """The stored answer of plan ``plan_id``: 404 naming ``id`` when there is none or it belongs
        to another API key than ``owner_key``, 409 while its job has not finished (done)."""
        job = self.queue.get(plan_id, KIND, "plan", owner_key)
        if job.state != "done" or job.result is None:
            raise ServiceError(409, f"plan {plan_id!r} is not ready: its job is {job.state}"
                               + (f" ({job.error})" if job.error else "") + f"; see /v1/jobs/{plan_id}",
                               field="id", code="plan_not_ready")
        return job.result

    def plan(self, plan_id: str, owner_key: str | None = None) -> Plan:
        """The stored plan ``plan_id`` as the solvers' :class:`~solvers.planning.Plan` (errors as :meth:`get`)."""
        return Plan.from_dict(self.get(plan_id, owner_key))

    def _run(self, store: JobStore, job: Job, context: JobContext) -> None:
        try:
            run = prepare_plan(self.app_state, PlanRequest.model_validate_json(json.dumps(job.spec["body"])))
        except (ServiceError, ValueError) as exc:  # a server restarted with other limits or robots
            store.finish(job.id, "failed", error=str(getattr(exc, "detail", exc)), owner=context.owner)
            return
        run_job(store, job, context, run, lambda body: _answer(job.id, body))


def following_resolver(opening, plan: Plan, time_limit: float | None):
    """The qp resolver of a streaming session that follows ``plan``: the opening's qp block (its
    backend, margin, ...) with the plan's sign policy and max_acceleration. A 422
    (the session's error frame) names the field that does not fit the plan."""
    if opening.resolver != "qp":
        raise ServiceError(422, f"a session following a plan takes resolver 'qp', got {opening.resolver!r}",
                           field="resolver", code="invalid_plan")
    if abs(opening.control_period - plan.scenario.control_period) > 1e-12 * plan.scenario.control_period:
        raise ServiceError(422, f"the plan was made for control_period {plan.scenario.control_period:g} s, got "
                           f"{opening.control_period:g} s", field="control_period", code="invalid_plan")
    block = block_of(opening)
    given = set() if block is None else block.model_fields_set
    for name, value in (("sign_policy", "plan"), ("max_acceleration", plan.max_acceleration)):
        if name in given and getattr(block, name) != value:
            raise ServiceError(422, f"the plan sets {name} to {value!r}; leave it out or give that value",
                               field=f"qp.{name}", code="invalid_plan")
    parameters = parameters_of("qp", block, time_limit) or QpParameters()
    try:
        parameters = replace(parameters, sign_policy="plan", max_acceleration=plan.max_acceleration)
    except ParameterError as exc:
        raise ServiceError(422, exc.message, field=f"qp.{exc.field}", code="invalid_parameters") from None
    return make_resolver("qp", parameters)


def stored_plan(state, opening, owner_key: str | None = None) -> Plan | None:
    """The plan a streaming session's opening names (None: it names none), checked against the
    opening's robot; the store's 404/409 are reported at ``plan`` (404 too for a plan of another
    API key than the session's ``owner_key``)."""
    if opening.plan is None:
        return None
    try:
        plan = state.plan_jobs.plan(opening.plan, owner_key)
    except ServiceError as exc:
        raise ServiceError(exc.status, exc.detail, field="plan", code=exc.code) from None
    if plan.robot != opening.robot:
        raise ServiceError(422, f"plan {opening.plan!r} was made for robot {plan.robot!r}, not {opening.robot!r}",
                           field="robot", code="invalid_plan")
    return plan
