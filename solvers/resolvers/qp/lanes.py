"""The null-space lanes of the qp: answers straight from the task on the paper's 1-D kernel.

With J* not damped and a one-dimensional kernel every task solution is theta_dot = p + z n, and
the slack QP needs no generic solver: one lane object per way of choosing z, each answering a
:class:`~solvers.resolvers.base.Resolution` or None (the general path of :mod:`.resolver` then
answers from the start, so fallbacks and reasons are reported as usual):

* :class:`ClosedFormLane`: keep's signs and both closed-form stages (:func:`.line.fast_lane`);
* :class:`IntervalLane`: the ``interval`` choice (:mod:`.intervals`), or the ``preview`` or
  ``plan`` point (:mod:`.preview`, :mod:`.planned`), checked by :func:`.line.line_answer`; it hands
  over to :class:`TaskRelaxation` where ``task_tolerance`` lets the task give;
* :class:`TaskRelaxation`: the bounded relaxation and the way back from it (:mod:`.relaxation`).

:class:`NullSpaceLanes` tries them in that order. Every lane reads the call's
:class:`.constraints.QpConstraints` and nothing else about the constraints.
"""

from __future__ import annotations

import math

import numpy as np

from ...band import line_intervals
from ...limits import held_at_bounds
from ...parameters.notes import Note
from ..base import FLOOR_TOLERANCE, Resolution, Status, VelocityTask
from .answers import floor_slack_note, lane_details, limit_notes, slewing_note
from .constraints import QpConstraints, null_coordinate, slew_bounds
from .intervals import IntervalChoice, interval_for_task
from .line import fast_lane, line_answer, solve_line
from .planned import planned_choice
from .preview import preview_for_task
from .problem import Stage
from .relaxation import objective as relaxation_objective
from .relaxation import relaxed_velocity, returning_velocity
from .verify import RESIDUAL_TOLERANCE

_OK, _DEGRADED = Status.OK, Status.DEGRADED


class ClosedFormLane:
    """keep's signs, read inside the kernel's pass, and the first feasible closed-form stage with z
    in the constraints' window (the box and the slew); the kernel checks the answer (the
    tolerances of :mod:`.verify`) in the same call."""

    def __init__(self, parameters):
        self.parameters = parameters

    def answer(self, task: VelocityTask, constraints: QpConstraints) -> Resolution | None:
        vs = task.stribeck_velocity
        found = fast_lane(task.jacobian, task.twist, task.pinv.null_vector, task.particular, task.dq_now, vs,
                          constraints, self.parameters)
        if found is None:
            return None
        stage, dq, slack, signs, objective = found
        held = () if task.bounds is None else held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)[0]
        notes = []
        if stage is Stage.SLACK:
            active = [i for i, value in enumerate(slack) if value > 0.0]
            if active:
                notes.append(floor_slack_note(active))
        limited = limit_notes(task, held, signs, constraints.floor, notes)
        details = lane_details("closed_form", stage.value, slack, signs, objective, constraints.floor)
        return Resolution(dq, _DEGRADED if notes else _OK, details, notes, limited)


class TaskRelaxation:
    """A small, stated task error instead of a joint in the band, and the way back to the task,
    for the :class:`IntervalLane` (``task_tolerance`` set; :mod:`.relaxation` has the maths)."""

    def __init__(self, parameters):
        self.parameters = parameters

    def relaxed(self, task: VelocityTask, constraints: QpConstraints, exact: np.ndarray) -> Resolution | None:
        """The bounded task relaxation of ``exact`` (the lane's answer, some joints in the band),
        or None: a band-free z exists within this call's reach (a plan that chose the band there is
        not overruled), or no answer clears the band within ``task_tolerance``."""
        lower, upper = constraints.box()
        floor, reach = constraints.floor, constraints.reach
        n_list, p_list, now_list = task.pinv.null_vector.tolist(), task.particular.tolist(), task.dq_now.tolist()
        z_now = null_coordinate(n_list, now_list, p_list)
        lo, hi = slew_bounds(z_now, n_list, p_list, now_list, reach)  # (-inf, inf) for an unbounded reach
        if any(a <= hi and b >= lo for a, b in line_intervals(n_list, p_list, floor, upper, lower).intervals):
            return None
        tolerance = self.parameters.task_tolerance
        found = relaxed_velocity(task.jacobian, task.twist, exact, task.dq_now, lower, upper, floor, reach, tolerance)
        if found is None:
            return None
        dq, error = found
        if not (np.all(np.isfinite(dq)) and np.all(np.abs(dq) >= floor * (1.0 - FLOOR_TOLERANCE))):
            return None
        notes = [Note("task_relaxed", f"task relaxed within task_tolerance: ||J theta_dot - x_dot|| = {error:.3g} "
                 f"(tolerance {tolerance:.3g}) to keep every joint clear of the band")]
        return self._answer(task, constraints, dq, exact, error, [0.0] * dq.shape[0], notes)

    def returning(self, task: VelocityTask, constraints: QpConstraints, exact: np.ndarray) -> Resolution | None:
        """Back towards the task at the slew bound after a relaxation (:func:`.relaxation.returning_velocity`),
        or None when theta_dot_now meets the task (the exact answer's step is the task's own change)
        or the way back would leave a task error beyond ``task_tolerance``."""
        if float(np.linalg.norm(task.jacobian @ task.dq_now - task.twist)) <= RESIDUAL_TOLERANCE:
            return None
        lower, upper = constraints.box()
        dq, error = returning_velocity(task.jacobian, task.twist, exact, task.dq_now, lower, upper, constraints.reach)
        if not (np.all(np.isfinite(dq)) and error <= self.parameters.task_tolerance):
            # beyond the tolerance (e.g. a measured theta_dot_now far off the task: a servo's
            # error, not a relaxation to leave): the exact answer stands
            return None
        notes = [Note("task_returning", "returning to the task after a relaxation at the slew bound: "
                      f"||J theta_dot - x_dot|| = {error:.3g}")]
        slack = np.maximum(constraints.floor - np.abs(dq), 0.0)
        slack = np.where(slack > FLOOR_TOLERANCE * task.stribeck_velocity, slack, 0.0).tolist()
        return self._answer(task, constraints, dq, exact, error, slack, notes)

    @staticmethod
    def _answer(task: VelocityTask, constraints: QpConstraints, dq: np.ndarray, exact: np.ndarray, error: float,
                slack: list, notes: list[Note]) -> Resolution:
        """A relaxed or returning theta_dot as the QP's ``degraded`` answer, stage ``relaxed``."""
        vs = task.stribeck_velocity
        signs = [1 if v >= 0 else -1 for v in dq.tolist()]
        held = () if task.bounds is None else held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)[0]
        limited = limit_notes(task, held, signs, constraints.floor, notes)
        details = lane_details("relaxation", Stage.RELAXED.value, slack, signs,
                               relaxation_objective(dq, error, exact, vs), constraints.floor, error)
        return Resolution(dq, _DEGRADED, details, notes, limited)


class IntervalLane:
    """The ``interval`` policy's answer, or the ``preview`` policy's when the task carries a
    preview, or the ``plan`` policy's when it carries a plan's follower, checked by
    :func:`.line.line_answer`. Where no band-free interval exists, keep's signs and the slack
    stage's minimiser within the constraints' window."""

    def __init__(self, parameters):
        self.parameters = parameters
        self.relaxation = TaskRelaxation(parameters)
        self.look_ahead = _LOOK_AHEAD.get(parameters.sign_policy)

    def answer(self, task: VelocityTask, constraints: QpConstraints) -> Resolution | None:
        """None when the slack stage is infeasible (the box with the task) or the check fails."""
        parameters = self.parameters
        choice = None if self.look_ahead is None else self.look_ahead(task, constraints, parameters)
        planned = choice is not None  # a point of the preview's or the plan's path, not an interval's
        if choice is None:
            choice = interval_for_task(task, constraints, parameters) or self._nowhere_clear(task, constraints)
        if choice is None:
            return None
        vs = task.stribeck_velocity
        stage = Stage.HARD if choice.inside else Stage.SLACK
        found = line_answer(task.jacobian, task.twist, task.pinv.null_vector, task.particular, task.dq_now,
                            choice.signs, stage, choice.z, vs, constraints, parameters)
        if found is None:
            return None
        dq, slack, objective = found
        active = [i for i, value in enumerate(slack) if value > 0.0]
        relaxed = self._relaxed_or_returning(task, constraints, dq, active, planned)
        if relaxed is not None:
            return relaxed
        notes = []
        if active:
            notes.append(slewing_note(active, _FOLLOWING.get(parameters.sign_policy, "following the preview plan")
                                      if planned else None))
        held = () if task.bounds is None else held_at_bounds(dq, task.bounds, FLOOR_TOLERANCE * vs)[0]
        signs = [1 if v > 0 else -1 for v in choice.signs]
        limited = limit_notes(task, held, signs, constraints.floor, notes)
        details = lane_details(parameters.sign_policy if planned else "interval", stage.value, slack, signs, objective,
                               constraints.floor)
        return Resolution(dq, _DEGRADED if notes else _OK, details, notes, limited)

    def _nowhere_clear(self, task: VelocityTask, constraints: QpConstraints) -> IntervalChoice | None:
        """No band-free interval: keep's signs and the slack stage's minimiser in the window (None:
        the slack stage is infeasible)."""
        _, z, signs = solve_line(task.pinv.null_vector.tolist(), task.particular.tolist(), task.dq_now.tolist(), None,
                                 task.stribeck_velocity, constraints, self.parameters, Stage.SLACK)
        return None if z is None else IntervalChoice(math.nan, math.nan, signs, math.nan, z, False, 0)

    def _relaxed_or_returning(self, task: VelocityTask, constraints: QpConstraints, exact: np.ndarray, active: list,
                              planned: bool) -> Resolution | None:
        """The :class:`TaskRelaxation` answer that replaces the exact one, if any (``task_tolerance`` set)."""
        parameters = self.parameters
        if parameters.task_tolerance is None:
            return None
        # Not while a preview plan is followed between plans (a period shorter than its step):
        # relaxed steps and plan-following steps would then alternate, and the command with them,
        # step after step (docs/qp.md, "What each way in buys", has the torque variation it causes).
        following = planned and parameters.sign_policy == "preview" and task.preview.follows_plans(task.period)
        if active and not following:
            relaxed = _unless_numeric_error(self.relaxation.relaxed, task, constraints, exact)
            if relaxed is not None:
                return relaxed
        reach = constraints.reach
        if task.period and math.isfinite(reach) and np.max(np.abs(exact - task.dq_now)) > reach * (1.0 + 1e-9):
            # theta_dot_now is off the line by more than one call's reach: the way back
            return _unless_numeric_error(self.relaxation.returning, task, constraints, exact)
        return None


class NullSpaceLanes:
    """The lanes for one :class:`.QpParameters`, tried in order: the interval lane (for the
    policies that choose along the line: ``interval``, ``preview``, ``plan``), then the closed
    form (keep's signs: every policy's fallback, :mod:`.signs`)."""

    def __init__(self, parameters):
        self.interval = IntervalLane(parameters) if parameters.sign_policy in LANE_POLICIES else None
        self.closed_form = ClosedFormLane(parameters)

    def answer(self, task: VelocityTask, constraints: QpConstraints) -> Resolution | None:
        """The lanes' answer, or None where the general path must answer: a damped J*, a kernel
        that is not one-dimensional, the relaxed stage needed, a failed check."""
        pinv = task.pinv
        if pinv.null_vector is None or pinv.damping > 0.0:
            return None
        if self.interval is not None:
            answer = self.interval.answer(task, constraints)
            if answer is not None:
                return answer
        return self.closed_form.answer(task, constraints)


def _unless_numeric_error(answer, *arguments):
    """``answer(*arguments)``, or None when it raises a numeric error: the task relaxation is an
    extra the exact answer does not depend on (scipy's bounded least squares refuses some
    degenerate boxes), so its failure leaves the exact answer standing."""
    try:
        return answer(*arguments)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None


#: The sign policies the interval lane answers: ``interval`` itself, and those that choose a point
#: of a path there (by their own function of the task, None where ``interval`` answers).
LANE_POLICIES = ("interval", "preview", "plan")
_LOOK_AHEAD = {"preview": preview_for_task, "plan": planned_choice}
_FOLLOWING = {"plan": "following the manoeuvre's plan"}
