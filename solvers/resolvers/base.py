"""The resolver front: run one resolver on one velocity task, with what every caller needs.

A resolver (:class:`~.task.Resolver`) turns a :class:`~.task.VelocityTask` into a
:class:`~.task.Resolution` (:mod:`.task` has the question every resolver answers).
:func:`resolve` wraps any resolver with timing, the common diagnostics, a NaN/inf guard, the
joint limits' safety layer and an honest status. The task types are importable from here too,
as the resolver interface's one module.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .. import _native
from ..limits import VelocityBounds, scale_into
from ..parameters.notes import Note
from .pinv import PINV
from .task import Resolution, Resolver, Status, VelocityTask

__all__ = [
    "FLOOR_TOLERANCE", "Diagnostics", "Resolution", "ResolveResult", "Resolver", "Status", "VelocityTask",
    "command_diagnostics", "resolve",
]

#: Relative tolerance of the floor |theta_dot_i| >= v_s and of the limits, as a fraction of v_s: a
#: speed within FLOOR_TOLERANCE v_s below the floor still counts as "at the floor" (QP solutions sit
#: exactly on it, and rounding must not count them as crawling), and the qp's verification allows
#: floor and limit violations of this size (:mod:`.qp.verify`).
FLOOR_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Diagnostics:
    """Diagnostics common to every resolver.

    Attributes:
        task_residual: ||J theta_dot - x_dot|| (mixed m/s and rad/s, as the twist).
        sigma_min: smallest singular value of J.
        damping: pseudo-inverse damping mu used (0 when J is well conditioned).
        min_abs_dq: min_i |theta_dot_i|, rad/s.
        joints_below_stribeck: indices i with |theta_dot_i| < v_s (1 - FLOOR_TOLERANCE).
        solve_time_us: wall time of the resolver call (pseudo-inverse included, J* excluded), us.
        notes: why the status is not ``ok``, if it is not (:class:`~solvers.parameters.notes.Note`: a code,
            the joints, a message).
        limited_joints: joints whose command a joint limit changed: scaled into the limits by the
            safety layer, or held at a bound by the QP (empty when no limit acted).
        limit_scale: the uniform factor s in [0, 1] the safety layer applied (1: none).
    """

    task_residual: float
    sigma_min: float
    damping: float
    min_abs_dq: float
    joints_below_stribeck: tuple[int, ...]
    solve_time_us: float
    notes: tuple[Note, ...] = ()
    limited_joints: tuple[int, ...] = ()
    limit_scale: float = 1.0


@dataclass(frozen=True)
class ResolveResult:
    resolver: str
    dq: np.ndarray
    status: Status
    diagnostics: Diagnostics
    details: Any  # the resolver's details dataclass, or None


def resolve(
    resolver: Resolver,
    jacobian: np.ndarray,
    twist: np.ndarray,
    dq_now: np.ndarray,
    stribeck_velocity: float,
    *,
    optimise: bool = True,
    period: float | None = None,
    bounds: VelocityBounds | None = None,
    preview=None,
) -> ResolveResult:
    """Run ``resolver`` (plain pinv when ``optimise`` is false) and add the common diagnostics.

    ``bounds`` (:func:`solvers.limits.velocity_bounds`) are the joint limits at this state: the
    resolver sees them in its task, and every answer then passes the safety layer
    (:func:`solvers.limits.scale_into`): a command outside the box is scaled uniformly into it,
    ``degraded``, with ``limited_joints`` and ``limit_scale`` saying what was done; one that
    can only be made safe by stopping (scale 0) is ``failed``. A state outside the position limits
    is ``failed`` with the zero command, not solved from.

    ``optimise=False`` is the paper's behaviour outside the window [t1, t2]. ``period`` (s), when
    the caller knows the time between its calls, lets a resolver bound how fast its answer moves; ``preview``
    (a run's :class:`~.qp.preview.PathPreview`, the simulator's) lets it look ahead. The pseudo-inverse
    (SVD) is built and timed here because every resolver needs it. Whatever happens inside, the
    answer is finite: a failure (including malformed input) is ``Status.FAILED`` with all-zero
    joint velocities and a note saying why. A damped pseudo-inverse (near-singular J) turns an
    ``ok`` into ``degraded``.

    This is the hot path of the service and of every simulation step: the diagnostics of a
    7-vector are one compiled call (:mod:`solvers._native`) rather than several numpy reductions,
    each of which costs more in call overhead than in arithmetic at this size.
    """
    if isinstance(stribeck_velocity, (tuple, list, np.ndarray)):  # one floor per joint
        return _resolve_with_joint_floors(resolver, jacobian, twist, dq_now, stribeck_velocity, optimise, period, bounds,
                                          preview)
    active = resolver if optimise else PINV
    start = time.perf_counter_ns()
    task, resolution = _guarded_call(active, jacobian, twist, dq_now, stribeck_velocity, period, bounds,
                                     preview if optimise else None, optimise)
    elapsed_us = (time.perf_counter_ns() - start) * 1e-3
    if task is None:  # the task could not even be formed: nothing about it is trustworthy
        return _untrustworthy(active.name, resolution, _joint_count(dq_now), elapsed_us)
    answer = _checked(resolution, task, bounds)
    if bounds is not None and answer.dq is not None:
        _safety_layer(answer, task, bounds)
    _status_policy(answer, task)
    diagnostics = Diagnostics(
        task_residual=answer.residual, sigma_min=task.pinv.sigma_min, damping=task.pinv.damping,
        min_abs_dq=answer.min_abs_dq, joints_below_stribeck=answer.below, solve_time_us=elapsed_us,
        notes=tuple(answer.notes), limited_joints=answer.limited, limit_scale=answer.limit_scale,
    )
    return ResolveResult(resolver=active.name, dq=answer.dq, status=answer.status, diagnostics=diagnostics,
                         details=resolution.details)


def _guarded_call(active: Resolver, jacobian, twist, dq_now, stribeck_velocity: float, period, bounds, preview,
                  optimise: bool) -> tuple[VelocityTask | None, Resolution]:
    """(the task, the resolver's resolution); the task is None when it could not be formed. A
    state outside the position limits is not solved from; a numeric error is a failed resolution."""
    task = None
    try:
        task = VelocityTask(jacobian, twist, dq_now, stribeck_velocity, period, bounds, preview)
        if bounds is not None and bounds.outside:  # no safe box here: stop, do not solve
            return task, Resolution(dq=None, status=Status.FAILED, limited=bounds.outside,
                                    notes=[Note("outside_position_limits", bounds.outside_note(), bounds.outside)])
        resolution = active.resolve(task)
        if optimise and active.name != "pinv" and task.pinv.null_rows.shape[0] == 0:
            # e.g. a 6-joint arm on a 6-D task: the answer is J^+ x_dot whatever the resolver
            resolution.notes = [*resolution.notes, Note("no_null_space", f"no null space (rank {task.pinv.rank} task "
                                                        f"on {task.dof} joints): {active.name} returns the "
                                                        "pseudo-inverse solution")]
        return task, resolution
    except _NUMERIC_ERRORS as exc:
        return task, Resolution(dq=None, status=Status.FAILED, notes=[Note("resolver_error", f"resolver error: {exc}")])


def _untrustworthy(name: str, resolution: Resolution, joints: int, elapsed_us: float) -> ResolveResult:
    """The failed answer to a call whose task could not be formed (v_s unknown: the zero command
    counts as below any positive v_s)."""
    diagnostics = Diagnostics(task_residual=_LARGEST, sigma_min=0.0, damping=0.0, min_abs_dq=0.0,
                              joints_below_stribeck=tuple(range(joints)), solve_time_us=elapsed_us,
                              notes=tuple(Note.of(note) for note in resolution.notes))
    return ResolveResult(resolver=name, dq=np.zeros(joints), status=Status.FAILED, diagnostics=diagnostics,
                         details=resolution.details)


@dataclass(slots=True)
class _Answer:
    """The answer being checked: the command (None: withheld) and what is known of it."""

    dq: np.ndarray | None
    status: Status
    notes: list[Note]
    limited: tuple[int, ...]
    limit_scale: float
    floor: float
    residual: float = 0.0
    min_abs_dq: float = 0.0
    below: tuple[int, ...] = ()

    def refuse(self, note: Note) -> None:
        """Withhold the command, saying why unless the resolver already failed."""
        if self.status is not Status.FAILED:
            self.notes.append(note)
        self.dq = None


def _checked(resolution: Resolution, task: VelocityTask, bounds: VelocityBounds | None) -> _Answer:
    """The resolution's command with its shape and finiteness checked and its diagnostics (one
    compiled pass, solvers/native/diagnostics.cpp: finiteness, ||J dq - x_dot||, speeds)."""
    limit_scale = 0.0 if bounds is not None and bounds.outside else resolution.limit_scale
    answer = _Answer(None, resolution.status, [Note.of(note) for note in resolution.notes], resolution.limited,
                     limit_scale, task.stribeck_velocity * _FLOOR)
    if resolution.dq is None:
        return answer
    dq = np.asarray(resolution.dq, dtype=float)
    if dq.shape != (task.dof,):
        answer.refuse(Note("wrong_shape", f"resolver returned {dq.shape} joint velocities for {task.dof} joints"))
        return answer
    finite, answer.residual, answer.min_abs_dq, answer.below = _native.diagnose(task.jacobian, task.twist, dq,
                                                                                answer.floor)
    answer.dq = dq
    if not finite:
        answer.refuse(NON_FINITE_NOTE)
    return answer


def _safety_layer(answer: _Answer, task: VelocityTask, bounds: VelocityBounds) -> None:
    """Scale a command outside the joint limits' box uniformly into it (:func:`solvers.limits.scale_into`);
    a command that only stopping makes safe is withheld. A QP answer verified on a bound to
    FLOOR_TOLERANCE v_s is clipped there, not scaled (rounding)."""
    scaling = scale_into(answer.dq, bounds, FLOOR_TOLERANCE * task.stribeck_velocity)
    answer.dq = scaling.dq
    if scaling.scale >= 1.0:
        return
    answer.limit_scale *= scaling.scale
    answer.limited = tuple(sorted(set(answer.limited).union(scaling.limited)))
    _, answer.residual, answer.min_abs_dq, answer.below = _native.diagnose(task.jacobian, task.twist, answer.dq,
                                                                           answer.floor)
    joints = tuple(scaling.limited)
    if scaling.scale > 0.0:
        if answer.status is Status.OK:
            answer.status = Status.DEGRADED
        answer.notes.append(scaled_note(scaling.scale, bounds, joints))
    else:
        answer.refuse(stop_note(bounds, joints))


def _status_policy(answer: _Answer, task: VelocityTask) -> None:
    """``degraded`` when a limit acted or J* was damped; ``failed`` with the zero command when the
    command was withheld, or cannot be checked (an overflowing residual)."""
    if (answer.limited or answer.limit_scale < 1.0) and answer.status is Status.OK:  # a bounded resolver's limits acted
        answer.status = Status.DEGRADED
    if answer.status is Status.OK and task.pinv.damping > 0.0:
        answer.status = Status.DEGRADED
        answer.notes.append(Note("near_singular", f"near-singular Jacobian (sigma_min={task.pinv.sigma_min:.3g}): "
                                 "damped pseudo-inverse"))
    if answer.dq is not None and not answer.residual <= _LARGEST:  # overflow or NaN (a non-finite twist)
        answer.refuse(OVERFLOW_NOTE)
    if answer.dq is None:
        answer.status = Status.FAILED
        answer.dq = np.zeros(task.dof)
        _, residual, answer.min_abs_dq, answer.below = _native.diagnose(task.jacobian, task.twist, answer.dq,
                                                                        answer.floor)
        answer.residual = residual if residual <= _LARGEST else _LARGEST


#: Why a command is withheld: not finite, or its residual overflows.
NON_FINITE_NOTE = Note("non_finite", "resolver produced non-finite joint velocities")
OVERFLOW_NOTE = Note("residual_overflow", "task residual is not representable (overflow): joint velocities withheld")


def scaled_note(scale: float, bounds: VelocityBounds, joints: tuple[int, ...]) -> Note:
    """The safety layer's note of a command scaled by ``scale`` into ``bounds`` for ``joints``."""
    return Note("joint_limit_scaled", f"joint velocities scaled by {scale:.3g} into the joint limits (direction "
                f"kept, twist followed {scale:.3g}x as fast): {bounds.describe(joints)}", joints)


def stop_note(bounds: VelocityBounds, joints: tuple[int, ...]) -> Note:
    """The safety layer's note of a command only stopping makes safe (``joints`` at their limits)."""
    return Note("joint_limit_stop", "no motion along this command is within the joint limits: "
                f"{bounds.describe(joints)} at its limit; zero command", joints)


def pinv_note(note: Note) -> Note:
    """A note of the plain J^+ x_dot part of a window blend (:func:`solvers.stepping.blend`), as
    the blend reports it."""
    return Note(note.code, f"pinv: {note.message}", note.joints)


def command_diagnostics(jacobian, twist, dq, stribeck_velocity) -> tuple[float, float, tuple[int, ...]]:
    """(||J dq - x_dot||, min_i |dq_i|, the joints with |dq_i| < v_s (1 - FLOOR_TOLERANCE)) of a
    command ``dq`` that no single resolver call produced (a blend of two answers); v_s is one
    value or one per joint."""
    floors = np.asarray(stribeck_velocity, dtype=float)
    if floors.ndim == 0:
        _, residual, min_abs_dq, below = _native.diagnose(jacobian, twist, dq, float(floors) * _FLOOR)
        return residual, min_abs_dq, below
    _, residual, min_abs_dq, _ = _native.diagnose(jacobian, twist, dq, 0.0)
    return residual, min_abs_dq, tuple(np.flatnonzero(np.abs(dq) < floors * _FLOOR).tolist())


def _resolve_with_joint_floors(resolver, jacobian, twist, dq_now, floors, optimise, period, bounds,
                               preview=None) -> ResolveResult:
    """:func:`resolve` with a floor v_i per joint (rad/s, m/s for a prismatic joint).

    In the floor-scaled joint rates u_i = theta_dot_i v_min / v_i every floor is the one v_min:
    |u_i| >= v_min exactly when |theta_dot_i| >= v_i. The resolver solves J S u = x_dot with
    S = diag(v_i / v_min) (the limits' box scaled alike), and theta_dot = S u. Equal floors are
    the plain call; otherwise the minimum norm of pinv (and of every null-space step) is taken in
    u, i.e. each joint's rate measured in units of its own floor, which is also what makes rad/s
    and m/s comparable. ``min_abs_dq`` is then min_i |theta_dot_i| over joints of mixed units,
    and a QP's ``details.floor`` is v_min (1 + margin) in u.
    """
    floors = np.asarray(floors, dtype=float)
    reference = float(floors.min()) if floors.size else math.nan
    if floors.ndim != 1 or floors.size == 0 or np.all(floors == reference):
        return resolve(resolver, jacobian, twist, dq_now, reference, optimise=optimise, period=period, bounds=bounds,
                       preview=preview)
    dq_now = np.asarray(dq_now, dtype=float)
    jacobian = np.asarray(jacobian, dtype=float)
    if not reference > 0.0 or dq_now.shape != floors.shape or jacobian.ndim != 2 or jacobian.shape[1] != floors.size:
        # a malformed call: the plain path reports it as a failed answer naming the problem
        return resolve(resolver, jacobian, twist, dq_now, reference, optimise=optimise, period=period, bounds=bounds,
                       preview=preview)
    scale = floors / reference
    if bounds is not None:
        bounds = replace(bounds, lower=bounds.lower / scale, upper=bounds.upper / scale)
    result = resolve(resolver, jacobian * scale, twist, dq_now / scale, reference, optimise=optimise, period=period,
                     bounds=bounds, preview=preview)
    dq = result.dq * scale
    note = Note("per_joint_floors", "per-joint Stribeck velocities: solved in floor-scaled joint rates "
                "theta_dot_i v_min / v_i")
    diagnostics = replace(result.diagnostics, min_abs_dq=float(np.abs(dq).min()),
                          notes=(*result.diagnostics.notes, note))
    return ResolveResult(result.resolver, dq, result.status, diagnostics, result.details)


def _joint_count(dq_now) -> int:
    shape = np.shape(dq_now)
    return shape[0] if len(shape) == 1 else 0


_LARGEST = float(np.finfo(float).max)
_FLOOR = 1.0 - FLOOR_TOLERANCE
_NUMERIC_ERRORS = (np.linalg.LinAlgError, ValueError, TypeError, FloatingPointError, ArithmeticError)
