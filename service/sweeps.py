"""Sweeps, the application side: a spec becomes a plan, runs become stored rows, rows become
statistics, tables and plots. The HTTP router and the ``stribeck sweep`` command both drive
:func:`run_sweep` over a :class:`service.job_store.JobStore`.

A spec is validated whole before anything runs: every grid point is translated into a simulator
scenario (a bad combination is a 422 naming ``grid.FIELD`` or ``scenario.FIELD``), every variant's
parameter block builds its resolver, and the sweep's size is held against the limits (runs, and
control steps: the physics work) before a job exists.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import itertools
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import anyio
from pydantic import ValidationError

from schemas.simulation import ScenarioOverrides
from schemas.sweeps import SweepSpec
from solvers.friction import FrictionParameterError
from solvers.sweep import (
    STATISTIC_METRICS,
    FrictionRange,
    RandomDraws,
    SweepPlan,
    Variant,
    metric_values,
    paired_statistics,
)

from .body import reject_control_characters
from .extras import import_extra
from .job_queue import JobContext, JobKind, JobQueue
from .job_store import Job, JobStore
from .problems import ServiceError, field_name
from .plan_limits import check_followers
from .sweep_engines import EngineUnavailable, default_workers, make_engine, reap_orphans
from .resolvers import parameters_for, resolver_for
from .translate import scenario_for


KIND = "sweep"
#: Runs per committed batch: one run, so a kill loses at most the runs in flight.
BATCH_SIZE = 1
#: Default limits (the server's settings override them): runs, and control steps over all runs.
MAX_RUNS = 20_000
MAX_CONTROL_STEPS = 20_000_000


def spec_id(spec: SweepSpec) -> str:
    """A stable id of what a spec runs (the engine does not change the rows, so it is left out)."""
    canonical = json.dumps(spec.model_dump(mode="json", exclude={"engine"}), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:32]


def _grid_points(spec: SweepSpec) -> list[dict[str, Any]]:
    grid = spec.grid_items()
    names = list(grid)
    return [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))]


def _grid_scenario(base: dict[str, Any], point: dict[str, Any]) -> ScenarioOverrides:
    """The base scenario (dumped once per spec) with a grid point's values set."""
    data = {**base, "friction": dict(base.get("friction", {}))}
    for name, value in point.items():
        if name.startswith("friction."):
            data["friction"][name.removeprefix("friction.")] = value
        else:
            data[name] = value
    if not data["friction"]:
        del data["friction"]
    try:
        return ScenarioOverrides.model_validate_json(json.dumps(data))
    except ValidationError as exc:
        error = exc.errors(include_url=False)[0]
        raise ServiceError(422, f"{error['msg']} (grid point {point})", field=_prefixed(field_name(error["loc"]), point),
                           code="invalid_grid") from None


def _prefixed(field: str, point: dict[str, Any]) -> str:
    """``grid.FIELD`` when the grid set the field at fault, else ``scenario.FIELD``."""
    for name in point:
        if field == name or field.startswith(name + ".") or field.startswith(name + "["):
            return f"grid.{name}"
    return f"scenario.{field}"


def check_size(spec: SweepSpec, max_runs: int, max_control_steps: int | None = None, plan: SweepPlan | None = None) -> int:
    """The number of runs; 422 naming the limit when over ``max_runs`` (or, given the plan, when its
    control steps exceed ``max_control_steps``)."""
    points = 1
    for values in spec.grid_items().values():
        points *= len(values)
    draws = spec.random.count if spec.random is not None else 1
    runs = points * draws * len(spec.variants)
    if runs > max_runs:
        field = "random.count" if spec.random is not None else "grid"
        raise ServiceError(422, f"{points} grid points x {draws} draws x {len(spec.variants)} variants = {runs} runs "
                                f"exceeds this server's limit of {max_runs} runs per sweep (max_sweep_runs)",
                           field=field, code="sweep_too_large")
    if plan is not None and max_control_steps is not None and plan.control_steps() > max_control_steps:
        raise _too_many_steps(str(plan.control_steps()), max_control_steps)
    return runs


def _too_many_steps(steps: str, limit: int) -> ServiceError:
    return ServiceError(422, f"the sweep has {steps} control steps (runs x duration / control_period), above this "
                             f"server's limit of {limit} (max_sweep_control_steps)",
                        field="scenario.control_period", code="sweep_too_large")


def check_labels(spec: SweepSpec) -> None:
    """422 naming ``variants[i].label`` for a label with a control character: labels are the
    rows' first column, in CSV and in a terminal."""
    for i, entry in enumerate(spec.variants):
        if entry.label is not None:
            reject_control_characters(entry.label, f"variants[{i}].label")


def random_draws(spec: SweepSpec) -> RandomDraws | None:
    """The spec's random block as :class:`RandomDraws`; a friction parameter both drawn and on the
    grid is a 422 (one of them would silently win)."""
    if spec.random is None:
        return None
    ranges = spec.random.friction_ranges()
    gridded = {name.removeprefix("friction.") for name in spec.grid_items() if name.startswith("friction.")}
    for name in ranges:
        if name in gridded:
            raise ServiceError(422, f"friction.{name} is both on the grid and drawn at random; vary it one way",
                               field=f"random.friction.{name}", code="invalid_random")
    friction = tuple(FrictionRange(name, r["low"], r["high"], r["scale"]) for name, r in ranges.items())
    return RandomDraws(spec.random.count, spec.random.seed, spec.random.goal_offset, friction)


def plan_for(spec: SweepSpec, model_of: Callable[[str], Any], max_runs: int = MAX_RUNS,
             max_control_steps: int = MAX_CONTROL_STEPS) -> SweepPlan:
    """The spec as a :class:`SweepPlan`, every part checked (422 naming the field), the cheap parts
    (size, labels, variants, random block) before the grid points."""
    check_size(spec, max_runs)
    check_labels(spec)
    if spec.scenario.limits is not None:
        # Every run of a sweep uses the robot's joint limits; accepting a tighter block here and
        # running without it would silently change what the rows mean.
        raise ServiceError(422, "sweeps run with the robot's joint limits; tighter per-request limits are for "
                                "/v1/simulate and /v1/compare", field="scenario.limits", code="unsupported_in_sweeps")
    model = model_of(spec.scenario.robot)
    variants = []
    for i, (entry, label) in enumerate(zip(spec.variants, spec.labels())):
        resolver_for(entry, f"variants[{i}].")  # the parameter block builds, or 422 naming it
        variants.append(Variant(label, entry.resolver, parameters_for(entry)))
    random = random_draws(spec)
    scenarios, values = _grid_scenarios(spec, model, max_control_steps)
    try:
        plan = SweepPlan(model.robot, tuple(scenarios), tuple(values), tuple(variants), random)
    except FrictionParameterError as exc:  # a corner of the friction ranges the friction model refuses
        drawn = random is not None and exc.field in {r.name for r in random.friction}
        raise ServiceError(422, f"random.friction: {exc}", field="random.friction" + (f".{exc.field}" if drawn else ""),
                           code="invalid_random") from None
    check_size(spec, max_runs, max_control_steps, plan)
    return plan


def _grid_scenarios(spec: SweepSpec, model, max_control_steps: int | None) -> tuple[list, list[dict[str, Any]]]:
    """Every grid point as a simulator scenario, and the point's values (422 naming ``grid.FIELD``
    or ``scenario.FIELD``). Stops at the first point that takes the sweep past
    ``max_control_steps``: the work of checking an oversized sweep is bounded by the limit."""
    base = spec.scenario.model_dump(mode="json", exclude_none=True)
    runs_per_point = (spec.random.count if spec.random is not None else 1) * len(spec.variants)
    scenarios, values, steps = [], [], 0
    for point in _grid_points(spec):
        # This runs in a thread beside the event loop. Python lets a thread that waits for the
        # interpreter lock take it only every switch interval (5 ms), and a status request waits
        # for it at each of its many steps. Letting go of the lock here, between points, keeps
        # those requests from queueing behind a check of many points.
        time.sleep(0)
        overrides = _grid_scenario(base, point)
        try:
            scenario = scenario_for(model, overrides)
        except ServiceError as exc:
            exc.field = _prefixed(exc.field, point)
            if point:
                exc.detail = f"{exc.detail} (grid point {point})"
            raise
        steps += scenario.steps * runs_per_point
        if max_control_steps is not None and steps > max_control_steps:
            raise _too_many_steps(f"at least {steps}", max_control_steps)
        scenarios.append(scenario)
        values.append(point)
    return scenarios, values


def wire_scenario(robot: str, scenario: dict[str, Any]) -> dict[str, Any]:
    """A scenario in ``Scenario.to_dict`` layout as ``/v1/simulate`` takes it, so posting it with
    the row's variant reruns that row: every field the wire has, with its value (None inside a
    block means the block's default, so it is left out); fields the wire cannot set keep their
    defaults in every run."""
    wire = set(ScenarioOverrides.model_fields)
    out: dict[str, Any] = {"robot": robot}
    for name, value in scenario.items():
        if name not in wire or value is None:
            continue
        out[name] = {k: v for k, v in value.items() if v is not None} if isinstance(value, dict) else value
    out["base"] = {"position": list(scenario["base_position"]), "orientation": list(scenario["base_orientation"])}
    return out


def to_row(result: dict[str, Any], robot: str) -> dict[str, Any]:
    """A worker's result as a stored row (the scenario in the wire layout)."""
    return {**result, "scenario": wire_scenario(robot, result["scenario"])}


def statistics_of(rows: Sequence[dict[str, Any]], labels: Sequence[str]) -> list[dict[str, Any]]:
    return paired_statistics(rows, labels)


def run_sweep(
    store: JobStore,
    job_id: str,
    plan: SweepPlan,
    engine,
    *,
    robot: str,
    owner: str | None = None,
    batch_size: int = BATCH_SIZE,
    progress: Callable[[int, int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> str:
    """Run the job's missing runs on ``engine``, committing each finished batch, then store the
    statistics. Returns ``done``, ``cancelled`` (asked through the store; the statistics cover the
    runs that finished) or ``interrupted`` (``should_stop``, e.g. a server shutting down: the job is
    queued again with its finished runs). A failure marks the job failed and is re-raised. A process
    killed meanwhile leaves the job resumable."""
    missing = store.missing(job_id)
    total = plan.runs_total
    done = total - len(missing)
    if progress is not None:
        progress(done, total)
    state = "done"
    try:
        with contextlib.closing(engine.run(plan, missing, batch_size)) as finished:
            for results in finished:
                done = store.add_rows(job_id, [(r["run_index"], to_row(r, robot)) for r in results], owner)
                if progress is not None:
                    progress(done, total)
                if store.cancel_requested(job_id):
                    state = "cancelled"
                    break
                if should_stop is not None and should_stop():
                    # Queued again with its finished runs, or cancelled when the flag came meanwhile.
                    return "interrupted" if store.release(job_id, owner) == "queued" else "cancelled"
    except Exception as exc:
        store.finish(job_id, "failed", error=f"{type(exc).__name__}: {exc}", owner=owner)
        raise
    rows = store.rows(job_id)
    store.finish(job_id, state, result={"statistics": statistics_of(rows, plan.labels)}, owner=owner)
    return state


# --- tables ---------------------------------------------------------------------------------------

def _json(value) -> str:
    return json.dumps(value, allow_nan=False, separators=(",", ":"))


#: The integer columns of the rows' tables, and the metric columns (floats, but for the counts among
#: them); label, resolver, error, scenario and summary are text, and each ``varied.NAME`` column
#: takes the type of its values.
_INT_COLUMNS = ("run_index", "scenario_index", "statuses_ok", "statuses_degraded", "statuses_failed",
                "velocity_jumps", "sign_changes")
_METRIC_COLUMNS = (*STATISTIC_METRICS, "statuses_ok", "statuses_degraded", "statuses_failed",
                   "solve_time_us_p50", "solve_time_us_p99", "wall_time_s")


def rows_columns(rows: Sequence[dict[str, Any]]) -> dict[str, list]:
    """The rows as columns: run identity, the varied values, one column per statistic metric plus
    statuses and timings, and the full scenario and summary as JSON text."""
    varied_names = sorted({name for row in rows for name in row["varied"]})
    columns: dict[str, list] = {name: [] for name in ("run_index", "scenario_index", "label", "resolver", "error")}
    for name in varied_names:
        columns[f"varied.{name}"] = []
    for name in _METRIC_COLUMNS:
        columns[name] = []
    columns["scenario"], columns["summary"] = [], []
    for row in rows:
        for name in ("run_index", "scenario_index", "label", "resolver", "error"):
            columns[name].append(row[name])
        for name in varied_names:
            value = row["varied"].get(name)
            columns[f"varied.{name}"].append(value if isinstance(value, (int, float, str, type(None))) else _json(value))
        summary = row["summary"]
        values = {}
        if summary is not None:
            values = metric_values(summary)
            values.update({f"statuses_{k}": summary["statuses"][k] for k in ("ok", "degraded", "failed")})
            values.update({"solve_time_us_p50": summary["solve_time_us"]["p50"],
                           "solve_time_us_p99": summary["solve_time_us"]["p99"], "wall_time_s": summary["wall_time_s"]})
        for name in _METRIC_COLUMNS:
            columns[name].append(values.get(name))
        columns["scenario"].append(_json(row["scenario"]))
        columns["summary"].append(_json(summary) if summary is not None else None)
    return columns


def _csv_field(value) -> str:
    """RFC 4180: text quoted (inner quotes doubled, a formula neutralised), numbers bare, a missing
    value empty."""
    if value is None:
        return ""
    if isinstance(value, str):
        return '"' + _neutralised(value).replace('"', '""') + '"'
    return repr(value) if isinstance(value, float) else str(value)


#: First characters that make a spreadsheet evaluate a cell as a formula (OWASP's list for CSV
#: injection): such a text cell gets a leading ``'``, which spreadsheets show as text.
FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def _neutralised(text: str | None) -> str | None:
    return "'" + text if text and text.startswith(FORMULA_STARTS) else text


def rows_csv(rows: Sequence[dict[str, Any]]) -> bytes:
    """The rows' table as CSV, written with the standard library (no extra needed): every text
    cell a spreadsheet would run as a formula neutralised, number columns written as numbers (a
    negative number stays a number). A count the summary holds as a float (a sum over joints) is
    written as the integer of the Parquet column."""
    columns = rows_columns(rows)
    for name in _INT_COLUMNS:
        columns[name] = [int(v) if isinstance(v, float) and v.is_integer() else v for v in columns[name]]
    lines = [",".join(_csv_field(name) for name in columns)]
    lines += [",".join(_csv_field(values[i]) for values in columns.values()) for i in range(len(rows))]
    return ("\n".join(lines) + "\n").encode()


def rows_parquet(rows: Sequence[dict[str, Any]]) -> bytes:
    """The rows' table as Parquet: pyarrow, the ``parquet`` extra (:class:`service.extras.MissingExtra`
    when it is absent)."""
    pa = import_extra("parquet")
    pq = import_extra("parquet", "pyarrow.parquet")
    types = {name: pa.float64() for name in _METRIC_COLUMNS}
    types.update({name: pa.int64() for name in _INT_COLUMNS})
    types.update({name: pa.string() for name in ("label", "resolver", "error", "scenario", "summary")})
    table = pa.table({name: pa.array(values, type=types.get(name)) for name, values in rows_columns(rows).items()})
    out = io.BytesIO()
    pq.write_table(table, out)
    return out.getvalue()


def write_outputs(out_dir: Path, rows: Sequence[dict[str, Any]], statistics: list[dict[str, Any]],
                  labels: Sequence[str], plots: bool = True, parquet: bool = True) -> list[Path]:
    """``rows.csv``, ``rows.parquet`` (unless ``parquet`` is false), ``statistics.json`` and one
    ``plot-METRIC.png`` per metric (unless ``plots`` is false), each written beside and renamed into
    place (never half-written)."""
    written = []

    def put(name: str, data: bytes) -> None:
        path = out_dir / name
        partial = out_dir / f".{name}.partial"
        partial.write_bytes(data)
        partial.replace(path)
        written.append(path)

    put("rows.csv", rows_csv(rows))
    if parquet:
        put("rows.parquet", rows_parquet(rows))
    put("statistics.json", json.dumps({"labels": list(labels), "statistics": statistics}, indent=1,
                                      allow_nan=False).encode())
    if plots:
        from .sweep_plots import plot_metric  # matplotlib only when drawing

        for metric in STATISTIC_METRICS:
            out = io.BytesIO()
            plot_metric(rows, labels, metric, out)
            put(f"plot-{metric}.png", out.getvalue())
    return written



# --- the server's sweeps --------------------------------------------------------------------------

class SweepManager:
    """The server's sweeps: ``sweep`` jobs of the server's :class:`service.job_queue.JobQueue`.

    :meth:`create` checks a spec, cheapest first, and queues its job: the spec's size and engine
    (on the event loop, no I/O), then the queue's room (a store count), and only then every grid
    point (the costly part, ~0.3 ms a point), in threads of its own, at most
    ``max_sweep_validations`` at once: one more is refused with 429 at once, and the threads that
    serve the status routes (GET and DELETE of a job or sweep, rows, plots) never wait behind them.
    The queue's sweep drivers (``max_running_sweeps``) take queued jobs, so a sweep survives a
    restart and resumes with its missing runs. A driver only waits on its engine's worker
    processes, which run at lower CPU priority (``sweep_worker_niceness``) and, by default, on one
    core fewer than the machine has: ``/v1/resolve`` keeps a core and the event loop.
    """

    def __init__(self, settings, robots, queue: JobQueue):
        self.settings = settings
        self.robots = robots
        self.queue = queue
        self.validations = anyio.CapacityLimiter(settings.max_sweep_validations)
        # Where the local engine's processes record themselves; those of a server that is gone are
        # killed now, before any sweep of this one starts.
        self.registry = Path(settings.data_dir) / "sweep-processes"
        reap_orphans(self.registry)
        queue.register(JobKind(KIND, "sweep", self._run))

    @property
    def store(self) -> JobStore:
        return self.queue.store

    def engine_for(self, name: str):
        workers = self.settings.sweep_workers or default_workers(leave_free=1)
        return make_engine(name, workers, niceness=self.settings.sweep_worker_niceness,
                           ray_address=self.settings.ray_address, registry=self.registry)

    async def create(self, spec: SweepSpec, owner_key: str | None = None) -> Job:
        """Check ``spec`` (422 naming the field, 429 when the queue or the checks are full) and queue
        its job for ``owner_key``."""
        if spec.engine not in self.settings.sweep_engines:
            raise ServiceError(422, f"this server runs sweeps on {', '.join(self.settings.sweep_engines)} only "
                                    "(sweep_engines)", field="engine", code="engine_unavailable")
        check_size(spec, self.settings.max_sweep_runs)
        check_labels(spec)
        await anyio.to_thread.run_sync(self.queue.ensure_room, KIND)
        if self.validations.available_tokens < 1:
            raise ServiceError(429, f"{self.settings.max_sweep_validations} sweep specs are being checked already, the "
                                    "most this server checks at once (max_sweep_validations); retry later",
                               code="too_many_validations", headers={"Retry-After": self.queue.retry_after})
        plan = await anyio.to_thread.run_sync(self._plan, spec, limiter=self.validations)
        return await anyio.to_thread.run_sync(self.queue.submit, KIND, spec.model_dump(mode="json"), plan.runs_total,
                                              owner_key)

    def _plan(self, spec: SweepSpec) -> SweepPlan:
        plan = plan_for(spec, self.robots.get, self.settings.max_sweep_runs, self.settings.max_sweep_control_steps)
        followers = [resolver_for(entry) for entry in spec.variants]  # runs that plan first (qp 'plan' policy)
        for scenario in plan.grid:
            check_followers(self.settings, scenario, followers, [f"variants[{i}]." for i in range(len(followers))])
        try:
            self.engine_for(spec.engine)
        except EngineUnavailable as exc:
            raise ServiceError(422, str(exc), field="engine", code="engine_unavailable") from None
        return plan

    def get(self, job_id: str, owner_key: str | None = None) -> Job:
        return self.queue.get(job_id, KIND, "sweep", owner_key)

    def cancel(self, job_id: str, owner_key: str | None = None) -> Job:
        return self.queue.cancel(job_id, KIND, "sweep", owner_key)

    def _run(self, store: JobStore, job: Job, context: JobContext) -> None:
        try:
            spec = SweepSpec.model_validate(job.spec)
            plan = plan_for(spec, self.robots.get, self.settings.max_sweep_runs, self.settings.max_sweep_control_steps)
            engine = self.engine_for(spec.engine)
        except (ServiceError, EngineUnavailable, ValidationError) as exc:
            store.finish(job.id, "failed", error=str(getattr(exc, "detail", exc)), owner=context.owner)
            return
        run_sweep(store, job.id, plan, engine, robot=spec.scenario.robot, owner=context.owner,
                  should_stop=context.stopping)


def status_of(job: Job, base_url: str = "") -> dict[str, Any]:
    """A job as the wire's SweepStatus (statistics once finished, links to rows and plots, starting
    with ``base_url``: the configured public base URL, or empty for links relative to the root)."""
    spec = job.spec
    link = f"{base_url}/v1/sweeps/{job.id}"
    eta = None
    if job.state == "running" and job.started is not None and job.runs_done > 0:
        elapsed = max(0.0, time.time() - job.started)
        eta = elapsed / job.runs_done * (job.runs_total - job.runs_done)
    statistics = job.result["statistics"] if job.result else None
    return {
        "id": job.id,
        "state": job.state,
        "engine": spec.get("engine", "local"),
        "runs_done": job.runs_done,
        "runs_total": job.runs_total,
        "eta_seconds": eta,
        "created": job.created,
        "started": job.started,
        "finished": job.finished,
        "error": job.error,
        "statistics": statistics,
        "links": {
            "self": link,
            "rows": f"{link}/rows?format=json",
            "rows_csv": f"{link}/rows?format=csv",
            "rows_parquet": f"{link}/rows?format=parquet",
            "plots": {m: f"{link}/plots/{m}.png" for m in STATISTIC_METRICS} if job.state == "done" else {},
        },
    }
