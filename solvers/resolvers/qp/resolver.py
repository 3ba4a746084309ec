"""The slack QP resolver: signs, staged solve, fallback chain, verification, diagnostics.

The paper's case first (the fast lane: ``nullspace`` the first backend, a 1-D kernel, J* not
damped): both stages in closed form and the checked answer straight from the task, in
one compiled call (:mod:`.line`); anything it cannot answer goes to the general path from the start.

The general path, for one task: choose the floor sides sigma (:mod:`.signs`), build the scaled :class:`SlackQp`, and
try each backend of ``parameters.chain`` in turn. A backend runs the stages hard -> slack ->
relaxed, moving on only when a stage is infeasible (J* near-singular starts at relaxed).

Which stage is the first feasible one is decided exactly, once, in the reduced coordinates of
the null space (interval intersections for the paper's 1-D null space, see
:func:`.backends.nullspace.first_feasible_stage`), not by each generic solver's infeasibility
detection: ProxQP's certificate is unreliable on thin feasible sets (measured: "primal
infeasible" on 3 of 32 tasks with a known zero-slack solution, even at eps_primal_inf = 1e-12)
and slow on infeasible ones, and a false certificate would silently break the exact-penalty
property. A backend that claims that stage infeasible is rejected; if the decision cannot be made
(an error) the backends' own detection is used. The decision calls the null-space code directly,
not through ``BACKENDS``, so a fault injected there does not change it.

Each answer is verified (:mod:`.verify`); an exception, a non-solved status, an unverified
answer or an over-time answer rejects the backend and the next one is tried. The chain ends at
pinv (J^+ x_dot, floors not enforced), ``degraded``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ...limits import feasible_task_scale, held_at_bounds
from ...parameters.notes import Note
from ..base import Resolution, Status, VelocityTask
from . import backends
from .backends import QpSolution, SolverSettings
from .backends.nullspace import first_feasible_stage, solve_nullspace
from ...parameters.qp import QpDetails, QpFallback
from ...band import line_intervals
from .intervals import IntervalChoice, interval_for_task, null_coordinate, slew, slew_bounds, slew_reach, speed_bounds
from .line import fast_lane, line_answer, solve_line
from ...parameters.qp import QpParameters
from .planned import planned_choice
from .preview import PathPreview, preview_for_task
from .problem import SlackQp, Stage
from .relaxation import objective as relaxation_objective
from .relaxation import relaxed_velocity, returning_velocity
from ..base import FLOOR_TOLERANCE
from .verify import RESIDUAL_TOLERANCE, violations


@dataclass(slots=True)
class _Accepted:
    backend: str
    stage: Stage
    solution: QpSolution
    iterations: int
    dq: np.ndarray
    slack: np.ndarray
    task_slack: np.ndarray | None
    objective: float  # the slack QP's objective in scaled units (problem.objective)


class QpResolver:
    """theta_dot from the slack QP (see :mod:`.problem` for the maths)."""

    name = "qp"

    def __init__(self, parameters: QpParameters | None = None):
        if parameters is not None and not isinstance(parameters, QpParameters):
            raise TypeError(f"QpResolver expects QpParameters, got {type(parameters).__name__}")
        self.parameters = parameters = parameters or QpParameters()
        self.chain = backends.chain_of(parameters)  # raises UnknownBackendError for a backend not installed
        self.settings = SolverSettings(parameters.advanced.tolerance, parameters.time_limit_s, parameters.solver)
        self._fast = self.chain[0] == "nullspace"

    def path_preview(self) -> PathPreview | None:
        """A fresh look-ahead state for one run of tasks (the simulator asks for one per run), or
        None when this configuration does not preview (sign_policy other than ``preview``)."""
        if self.parameters.sign_policy != "preview":
            return None
        return PathPreview(self.parameters.preview.horizon, self.parameters.preview.step)

    def resolve(self, task: VelocityTask) -> Resolution:
        if task.preview is not None and task.pinv.null_vector is not None:
            # every call of a previewed sequence is seen, whichever path answers it
            task.preview.observe(task.pinv.null_vector, task.particular, task.period or 0.0)
        answer = self._resolve(task)
        if answer is not None:
            return answer
        # The task is infeasible within the joint limits: follow the same twist more slowly, at
        # the largest speed the limits allow (solvers.limits.feasible_task_scale), rather than
        # relax the equality (a least-squares miss of a twist that is far out of reach is a badly
        # scaled problem the generic backends spend their whole time limit on).
        lower, upper = SlackQp.from_task(task, self.parameters).velocity_box()
        v_s = task.stribeck_velocity
        scale = feasible_task_scale(task.particular, task.pinv.null_basis, lower * v_s, upper * v_s) * _SCALE_BACKOFF
        slower = VelocityTask(task.jacobian, scale * task.twist, task.dq_now, task.stribeck_velocity, task.period,
                              task.bounds)
        resolution = self._resolve(slower, scaled=True)
        resolution.limit_scale = scale
        resolution.notes.append(Note("twist_scaled", f"twist infeasible within the joint limits: followed {scale:.3g}x "
                                     "as fast (same direction)"))
        return resolution

    def _resolve(self, task: VelocityTask, scaled: bool = False) -> Resolution | None:
        """The answer for ``task``; None when the task is infeasible within its joint limits (J
        not damped) and ``scaled`` is false: the caller then scales the twist down first."""
        fallbacks: list[QpFallback] = []
        chain = self.chain
        if self._fast and backends.BACKENDS.get("nullspace") is solve_nullspace:
            limit = self.settings.time_limit_s
            start = 0.0 if limit is None else time.perf_counter()
            answer = self._fast_lane(task)
            if answer is not None:
                late = None if limit is None else self._over_time(time.perf_counter() - start)
                if late is None:
                    return answer
                fallbacks.append(QpFallback("nullspace", late))
                chain = chain[1:]
        problem = SlackQp.from_task(task, self.parameters)
        feasibility: list[bool | None] = []  # computed on first need, shared by the backends
        if not scaled and task.bounds is not None and not task.pinv.damped:
            try:
                feasibility.append(first_feasible_stage(problem))
            except Exception:  # noqa: BLE001 - undecided: the backends' own detection decides
                feasibility.append(None)
            if feasibility[0] is Stage.RELAXED:
                return None
        for name in chain:
            outcome = self._attempt(name, problem, feasibility)
            if isinstance(outcome, _Accepted):
                return self._answer(problem, outcome, fallbacks)
            fallbacks.append(QpFallback(name, outcome))
        return self._pinv_answer(problem, fallbacks)

    def _over_time(self, elapsed: float) -> str | None:
        """Why an answer that took ``elapsed`` seconds is rejected, or None if it is in time."""
        limit = self.settings.time_limit_s
        if limit is not None and elapsed > limit:
            return f"took {elapsed * 1e3:.3g} ms > time limit {limit * 1e3:.3g} ms"
        return None

    # -- the fast lane -------------------------------------------------------------------------
    def _fast_lane(self, task: VelocityTask) -> Resolution | None:
        """The paper's case (1-D kernel, null-space backend first), straight from the task.

        Signs, both closed-form stages and the answer with its verification (the tolerances of
        :mod:`.verify`) in one kernel call (:func:`.line.fast_lane`), then the details, without the
        general path's SlackQp, per-stage QpSolution round trips and numpy calls on 7-vectors
        (docs/qp.md has the measured gain). Anything unusual (damped J, another
        kernel size, relaxed stage needed, a failed check) returns None and the general path runs
        from the start, so fallbacks and reasons are reported as usual. Replacing
        ``BACKENDS["nullspace"]`` (fault injection) turns the lane off.
        """
        pinv = task.pinv
        normal = pinv.null_vector
        if normal is None or pinv.damping > 0.0:
            return None
        parameters = self.parameters
        vs = task.stribeck_velocity
        if parameters.sign_policy in _LANE_POLICIES:
            interval = self._interval_lane(task, normal, vs)
            if interval is not None:
                return interval
        # keep's signs, read inside the kernel's pass (the fallback of every policy, .signs)
        answer = fast_lane(task.jacobian, task.twist, normal, task.particular, task.dq_now, None, vs, parameters)
        if answer is None:
            return None
        stage, dq, slack, signs, objective = answer
        held = ()
        if task.bounds is not None:
            held, outside = held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)
            if outside:
                # The closed form knows one speed limit for all joints. Its answer, when within
                # the joint limits, is also the optimum with them (a subset holding the optimum);
                # outside them, the general path solves with the limits as bounds.
                return None
        notes = []
        if stage is Stage.SLACK:
            active = [i for i, value in enumerate(slack) if value > 0.0]
            if active:
                notes.append(_floor_slack(active))
        limited = _limit_notes(task, held, signs, (1.0 + parameters.margin) * vs, notes)
        details = _lane_details("closed_form", stage.value, slack, signs, objective, (1.0 + parameters.margin) * vs)
        return Resolution(dq, _DEGRADED if notes else _OK, details, notes, limited)

    def _interval_lane(self, task: VelocityTask, normal: np.ndarray, vs: float) -> Resolution | None:
        """The ``interval`` policy's answer (:mod:`.intervals`), or the ``preview`` policy's
        (:mod:`.preview`) when the task carries a preview, or the ``plan`` policy's (:mod:`.planned`)
        when it carries a plan's follower, checked by :func:`.line.line_answer`.

        Where no band-free interval exists, keep's signs and the slack stage's minimiser, slewed.
        None when the slack stage is infeasible (dq_max with the task) or the check fails: the
        general path answers.
        """
        parameters = self.parameters
        choice = _LOOK_AHEAD.get(parameters.sign_policy, _no_choice)(task, parameters)
        planned = choice is not None  # a point of the preview's or the plan's path, not an interval's
        if choice is None:
            choice = interval_for_task(task, parameters, task.period)
        if choice is None:  # nowhere band-free: keep's signs, the slack stage's minimiser, slewed
            normal_list, particular, current = normal.tolist(), task.particular.tolist(), task.dq_now.tolist()
            stage, z, signs = solve_line(normal_list, particular, current, None, vs, parameters, Stage.SLACK)
            if z is None:
                return None
            z = slew(z, null_coordinate(normal_list, current, particular), normal_list, particular, current,
                     slew_reach(parameters, task.period))
            choice = IntervalChoice(math.nan, math.nan, signs, math.nan, z, False, 0)
        stage = Stage.HARD if choice.inside else Stage.SLACK
        answer = line_answer(task.jacobian, task.twist, normal, task.particular, task.dq_now, choice.signs, stage,
                             choice.z, vs, parameters)
        if answer is None:
            return None
        dq, slack, objective = answer
        held = ()
        if task.bounds is not None:
            held, outside = held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)
            if outside:  # only the slewed slack answer can be: the general path solves with the bounds
                return None
        notes = []
        active = [i for i, value in enumerate(slack) if value > 0.0]
        # Not while a preview plan is followed between plans (a period shorter than its step):
        # relaxed steps and plan-following steps would then alternate, and the command with them,
        # step after step (docs/qp.md, "What each way in buys", has the torque variation it causes).
        following = planned and parameters.sign_policy == "preview" and task.preview.follows_plans(task.period)
        if active and parameters.task_tolerance is not None and not following:
            relaxed = _unless_numeric_error(self._relaxed, task, normal, dq, vs)
            if relaxed is not None:
                return relaxed
        if parameters.task_tolerance is not None and task.period and parameters.max_acceleration is not None:
            reach = parameters.max_acceleration * task.period
            if np.max(np.abs(dq - task.dq_now)) > reach * (1.0 + 1e-9):  # theta_dot_now may be off the line
                returning = _unless_numeric_error(self._returning, task, dq, vs, reach)
                if returning is not None:
                    return returning
        if active:
            doing = _FOLLOWING.get(parameters.sign_policy, "following the preview plan") if planned \
                else "moving between band-free intervals"
            notes.append(Note("following_plan" if planned else "slewing", f"{doing}: floor slack at joints {active}",
                              tuple(active)))
        signs = [1 if v > 0 else -1 for v in choice.signs]
        limited = _limit_notes(task, held, signs, (1.0 + parameters.margin) * vs, notes)
        details = _lane_details(parameters.sign_policy if planned else "interval", stage.value, slack, signs, objective,
                                (1.0 + parameters.margin) * vs)
        return Resolution(dq, _DEGRADED if notes else _OK, details, notes, limited)

    def _relaxed(self, task: VelocityTask, normal: np.ndarray, exact: np.ndarray, vs: float) -> Resolution | None:
        """The bounded task relaxation (:mod:`.relaxation`) of ``exact`` (the lane's answer, some
        joints in the band), or None: a band-free z exists within this call's reach (a plan that
        chose the band there is not overruled), or no answer clears the band within
        ``task_tolerance``."""
        parameters = self.parameters
        lower, upper = speed_bounds(task)
        floor = vs * (1.0 + parameters.margin)
        reach = slew_reach(parameters, task.period)
        n_list, p_list, now_list = normal.tolist(), task.particular.tolist(), task.dq_now.tolist()
        z_now = null_coordinate(n_list, now_list, p_list)
        lo, hi = slew_bounds(z_now, n_list, p_list, now_list, reach)  # (-inf, inf) for an unbounded reach
        if any(a <= hi and b >= lo for a, b in line_intervals(n_list, p_list, floor, upper, lower).intervals):
            return None
        found = relaxed_velocity(task.jacobian, task.twist, exact, task.dq_now, lower, upper, floor, reach,
                                 parameters.task_tolerance)
        if found is None:
            return None
        dq, error = found
        if not (np.all(np.isfinite(dq)) and np.all(np.abs(dq) >= floor * (1.0 - FLOOR_TOLERANCE))):
            return None
        notes = [Note("task_relaxed", f"task relaxed within task_tolerance: ||J theta_dot - x_dot|| = {error:.3g} "
                 f"(tolerance {parameters.task_tolerance:.3g}) to keep every joint clear of the band")]
        return self._relaxation_answer(task, dq, exact, error, [0.0] * dq.shape[0], notes)

    def _returning(self, task: VelocityTask, exact: np.ndarray, vs: float, reach: float) -> Resolution | None:
        """Back towards the task at the slew bound after a relaxation (:func:`.relaxation.returning_velocity`),
        or None when theta_dot_now meets the task (the exact answer's step is the task's own change)
        or the way back would leave a task error beyond ``task_tolerance``."""
        if float(np.linalg.norm(task.jacobian @ task.dq_now - task.twist)) <= RESIDUAL_TOLERANCE:
            return None
        lower, upper = speed_bounds(task)
        dq, error = returning_velocity(task.jacobian, task.twist, exact, task.dq_now, lower, upper, reach)
        if not (np.all(np.isfinite(dq)) and error <= self.parameters.task_tolerance):
            # beyond the tolerance (e.g. a measured theta_dot_now far off the task: a servo's
            # error, not a relaxation to leave): the exact answer stands
            return None
        notes = [Note("task_returning", "returning to the task after a relaxation at the slew bound: "
                      f"||J theta_dot - x_dot|| = {error:.3g}")]
        slack = np.maximum(vs * (1.0 + self.parameters.margin) - np.abs(dq), 0.0)
        slack = np.where(slack > FLOOR_TOLERANCE * vs, slack, 0.0).tolist()
        return self._relaxation_answer(task, dq, exact, error, slack, notes)

    def _relaxation_answer(self, task: VelocityTask, dq: np.ndarray, exact: np.ndarray, error: float, slack: list,
                           notes: list[Note]) -> Resolution:
        """A relaxed or returning theta_dot as the QP's ``degraded`` answer, stage ``relaxed``."""
        vs = task.stribeck_velocity
        floor = vs * (1.0 + self.parameters.margin)
        signs = [1 if v >= 0 else -1 for v in dq.tolist()]
        held = () if task.bounds is None else held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)[0]
        limited = _limit_notes(task, held, signs, floor, notes)
        details = _lane_details("relaxation", Stage.RELAXED.value, slack, signs,
                                relaxation_objective(dq, error, exact, vs), floor, error)
        return Resolution(dq, _DEGRADED, details, notes, limited)

    # -- one backend, all its stages ------------------------------------------------------------
    @staticmethod
    def _first_stage(name: str, problem: SlackQp, feasibility: list) -> tuple[Stage, Stage | None]:
        """Where backend ``name`` starts, and the first feasible stage when it is known."""
        if problem.task.pinv.damped:
            return Stage.RELAXED, Stage.RELAXED
        if name == "nullspace":  # its own stages are the exact feasibility test
            return Stage.HARD, None
        if not feasibility:
            try:
                feasibility.append(first_feasible_stage(problem))
            except Exception:  # noqa: BLE001 - undecided: the backends' own detection decides
                feasibility.append(None)
        known = feasibility[0]
        return (Stage.HARD if known is None else known), known

    def _attempt(self, name: str, problem: SlackQp, feasibility: list) -> _Accepted | str:
        """The verified answer of backend ``name``, or why it was rejected."""
        backend = backends.BACKENDS.get(name)
        if backend is None:
            return "not installed"
        # No generic solver gets NaN/inf data: it could poison a persistent solver object. (The
        # closed form just propagates NaN, and verification rejects it.)
        if name != "nullspace" and not problem.finite():
            return "non-finite problem data (J, x_dot, dq_now or J^+ x_dot)"
        stage, known = self._first_stage(name, problem, feasibility)
        start = time.perf_counter()
        iterations = 0
        while True:
            try:
                solution = backend(problem, stage, self.settings)
            except Exception as exc:  # noqa: BLE001 - an injected or real solver fault must not escape
                return f"{stage} stage raised {type(exc).__name__}: {exc}"
            if not isinstance(solution, QpSolution):
                return f"{stage} stage returned {type(solution).__name__}, not a QpSolution"
            iterations += int(solution.iterations)
            if solution.found:
                break
            if solution.infeasible and stage is known:
                return f"{stage} stage falsely reported infeasible ({solution.status}): it has a solution"
            if solution.infeasible and stage.next is not None:
                stage = stage.next
                continue
            return f"{stage} stage: {solution.status}"
        late = self._over_time(time.perf_counter() - start)
        if late is not None:
            return late
        n, scale = problem.n, problem.scale
        size = problem.layout_size(stage)
        x = solution.x if isinstance(solution.x, np.ndarray) else np.asarray(solution.x, dtype=float)
        if x.shape != (size,):
            return f"{stage} stage: solution has shape {x.shape}, expected ({size},)"
        u = x[:n]
        dq = u * scale
        hard = stage is Stage.HARD
        slack = np.zeros(n) if hard else x[n:2 * n] * scale
        reasons = violations(problem, stage, dq, slack)
        if reasons:
            return f"{stage} stage answer failed verification: {'; '.join(reasons)}"
        s = None
        if not hard:  # slack below the floor tolerance is rounding, not active slack
            s = x[n:2 * n]
            s = np.where(s > FLOOR_TOLERANCE, s, 0.0)
            slack = s * scale
        t = x[2 * n:] if stage is Stage.RELAXED else None
        task_slack = None if t is None else t * scale
        objective = problem.objective(u, s, t)
        return _Accepted(name, stage, solution, iterations, dq, slack, task_slack, objective)

    # -- answers ------------------------------------------------------------------------------
    def _answer(self, problem: SlackQp, accepted: _Accepted, fallbacks) -> Resolution:
        notes = []
        if fallbacks:
            notes.append(Note("fallback", "fallback: " + "; ".join(f"{f.backend}: {f.reason}" for f in fallbacks)))
        slack = accepted.slack.tolist()
        active = [i for i, value in enumerate(slack) if value > 0.0]
        if active:
            notes.append(_floor_slack(active))
        if accepted.stage is Stage.RELAXED:
            notes.append(Note("task_equality_relaxed", "task equality relaxed (near-singular J*): least-squares task error"))
        signs = _sign_list(problem)
        task = problem.task
        held = () if task.bounds is None else held_at_bounds(accepted.dq, task.bounds, FLOOR_TOLERANCE * problem.scale)[0]
        limited = _limit_notes(task, held, signs, problem.floor * problem.scale, notes)
        details = QpDetails(
            backend=accepted.backend, solver_status=accepted.solution.status, iterations=accepted.iterations,
            stage=str(accepted.stage), slack=slack, signs=signs, objective=accepted.objective,
            floor=problem.floor * problem.scale, fallbacks=fallbacks, task_slack_norm=_norm(accepted.task_slack),
        )
        return Resolution(dq=accepted.dq, status=Status.DEGRADED if notes else Status.OK, details=details, notes=notes,
                          limited=limited)

    def _pinv_answer(self, problem: SlackQp, fallbacks) -> Resolution:
        """Last resort: J^+ x_dot; floors are not enforced, their shortfall is reported as slack."""
        task = problem.task
        dq = task.particular  # a fresh array of this call's task: nothing else holds or changes it
        finite = bool(np.all(np.isfinite(dq)))
        residual = float(np.linalg.norm(task.jacobian @ dq - task.twist)) if finite else float("inf")
        slack = np.maximum(problem.floor * problem.scale - problem.signs * dq, 0.0) if finite else np.zeros(problem.n)
        notes = [Note("all_backends_failed", "every QP backend failed; answered with pinv: "
                      + "; ".join(f"{f.backend}: {f.reason}" for f in fallbacks))]
        if task.pinv.damped:  # resolve() adds its damping note only to an ``ok`` answer
            notes.append(Note("near_singular", f"near-singular Jacobian: damped pseudo-inverse "
                              f"(mu={task.pinv.damping:.3g}), task residual {residual:.3g}"))
        objective = problem.objective(dq / problem.scale, slack / problem.scale) if finite else 0.0
        details = QpDetails(
            backend="pinv", solver_status="pinv", iterations=0, stage="pinv", slack=slack.tolist(),
            signs=_sign_list(problem), objective=objective, floor=problem.floor * problem.scale, fallbacks=fallbacks,
            verified=finite and residual <= RESIDUAL_TOLERANCE,
        )
        if not finite:
            return Resolution(dq=None, status=Status.FAILED, details=details, notes=notes)
        return Resolution(dq=dq, status=Status.DEGRADED, details=details, notes=notes)


def _floor_slack(active: list[int]) -> Note:
    return Note("floor_slack", f"floor slack active at joints {active}", tuple(active))


def _limit_notes(task: VelocityTask, held: tuple[int, ...], signs, floor: float, notes: list[Note]) -> tuple[int, ...]:
    """The joints the limits held at a bound (``held``), with notes saying so (appended to ``notes``).

    Where a joint's floor side lies beyond its limits (sigma_i = +1 and upper_i < floor, or
    sigma_i = -1 and lower_i > -floor) no answer can keep both: the limits win and the floor
    takes slack; the note names those joints too.
    """
    bounds = task.bounds
    if bounds is None:
        return ()
    if held:
        notes.append(Note("joint_limit_bound", f"joint limits hold the answer at a bound: {bounds.describe(held)}", held))
    beyond = [i for i, (sign, low, high) in enumerate(zip(signs, bounds.lower.tolist(), bounds.upper.tolist()))
              if (sign > 0 and high < floor) or (sign < 0 and low > -floor)]
    if beyond:
        notes.append(Note("floor_beyond_limits", f"Stribeck floor beyond the joint limits at joints {beyond}: the limits "
                          "win (floor slack)", tuple(beyond)))
    return held


def _unless_numeric_error(answer, *arguments):
    """``answer(*arguments)``, or None when it raises a numeric error: the task relaxation is an
    extra the exact answer does not depend on (scipy's bounded least squares refuses some
    degenerate boxes), so its failure leaves the exact answer standing."""
    try:
        return answer(*arguments)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None


def _lane_details(lane: str, stage: str, slack, signs, objective: float, floor: float,
                  task_slack_norm: float = 0.0) -> QpDetails:
    """The details of an answer of the null-space lanes (closed form, interval, preview,
    relaxation): checked in the same pass, no backend iterations, no fallbacks."""
    return QpDetails(backend="nullspace", solver_status=lane, iterations=0, stage=stage, slack=slack, signs=signs,
                     objective=objective, floor=floor, task_slack_norm=task_slack_norm)


def _sign_list(problem: SlackQp) -> list[int]:
    return [1 if v > 0 else -1 for v in problem.signs.tolist()]


def _norm(vector: np.ndarray | None) -> float:
    return 0.0 if vector is None else float(np.linalg.norm(vector))


#: the twist is scaled to this fraction of the largest feasible one, so that the scaled task's
#: feasible set within the limits is not a single point (rounding would then call it infeasible)
_SCALE_BACKOFF = 1.0 - 1e-6
_OK, _DEGRADED = Status.OK, Status.DEGRADED
#: The sign policies the interval lane answers: ``interval`` itself, and those that choose a point
#: of a path there (by their own function of the task, None where ``interval`` answers).
_LANE_POLICIES = ("interval", "preview", "plan")


def _no_choice(task, parameters) -> None:
    return None


_LOOK_AHEAD = {"preview": preview_for_task, "plan": planned_choice}
_FOLLOWING = {"plan": "following the manoeuvre's plan"}


def readiness_variants() -> dict[str, QpParameters]:
    """One variant per installed QP backend, fallbacks disabled: the named backend itself must
    answer (the readiness probe's list, :meth:`solvers.parameters.ResolverSpec.readiness_variants`)."""
    return {f"qp/{backend}": QpParameters(backend=backend, fallbacks=()) for backend in backends.BACKENDS}
