"""The resolver interface: one velocity task in, joint velocities and diagnostics out.

Every resolver answers the same question at one instant: given the task Jacobian ``J`` (J* of
eq. 4, or its position rows for a 3-D task), the commanded twist ``x_dot`` (inertial frame), the
current joint velocities ``theta_dot_now`` and the Stribeck velocity ``v_s``, return ``theta_dot``
with ``J theta_dot = x_dot`` and, depending on the resolver, the joints kept out of
``|theta_dot_i| < v_s``.

:func:`resolve` wraps any resolver with what every caller needs: timing, the common diagnostics,
a NaN/inf guard and an honest status.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from ..linalg import Pseudoinverse, pseudoinverse

#: Relative tolerance below v_s that still counts as "at the floor": QP solutions sit exactly on
#: it, and rounding must not count them as crawling.
FLOOR_TOLERANCE = 1e-6


class Status(StrEnum):
    OK = "ok"
    DEGRADED = "degraded"  # something was relaxed: damping, slack, a fallback
    FAILED = "failed"  # no trustworthy answer; dq is all zeros (the safe command)


class VelocityTask:
    """One velocity-level problem, with its pseudo-inverse computed once.

    Attributes:
        jacobian: task Jacobian J (m, n); rows [v; omega] in inertial axes (or [v] for m = 3).
        twist: commanded task velocity x_dot (m,), inertial frame, m/s and rad/s.
        dq_now: current joint velocities theta_dot_now (n,), rad/s.
        stribeck_velocity: v_s > 0, rad/s.
        pinv: SVD (damped near singularities) pseudo-inverse of J.
        particular: the minimum-norm particular solution J^+ x_dot (eq. 8, first term).
    """

    __slots__ = ("jacobian", "twist", "dq_now", "stribeck_velocity", "pinv", "particular")

    def __init__(self, jacobian, twist, dq_now, stribeck_velocity: float, pinv: Pseudoinverse | None = None):
        self.jacobian = np.asarray(jacobian, dtype=float)
        self.twist = np.asarray(twist, dtype=float)
        self.dq_now = np.asarray(dq_now, dtype=float)
        self.stribeck_velocity = float(stribeck_velocity)
        self.pinv = pinv if pinv is not None else pseudoinverse(self.jacobian)
        self.particular = self.pinv.matrix @ self.twist

    @property
    def dof(self) -> int:
        return self.jacobian.shape[1]


@dataclass
class Resolution:
    """What a resolver returns: joint velocities, its own status and its specific details."""

    dq: np.ndarray
    status: Status = Status.OK
    details: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


class Resolver(Protocol):
    """A redundancy resolver selected by ``name``."""

    name: str

    def resolve(self, task: VelocityTask) -> Resolution: ...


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
        notes: why the status is not ``ok``, if it is not.
    """

    task_residual: float
    sigma_min: float
    damping: float
    min_abs_dq: float
    joints_below_stribeck: tuple[int, ...]
    solve_time_us: float
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class ResolveResult:
    resolver: str
    dq: np.ndarray
    status: Status
    diagnostics: Diagnostics
    details: dict[str, Any]


def resolve(
    resolver: Resolver,
    jacobian: np.ndarray,
    twist: np.ndarray,
    dq_now: np.ndarray,
    stribeck_velocity: float,
    *,
    optimise: bool = True,
) -> ResolveResult:
    """Run ``resolver`` (plain pinv when ``optimise`` is false) and add the common diagnostics.

    ``optimise=False`` is the paper's behaviour outside the window [t1, t2]. The pseudo-inverse
    (SVD) is built and timed here because every resolver needs it. Whatever happens inside, the
    answer is finite: a failure is ``Status.FAILED`` with all-zero joint velocities.
    """
    from .pinv import PINV  # local import: pinv imports this module

    active = resolver if optimise else PINV
    start = time.perf_counter_ns()
    task = None
    try:
        task = VelocityTask(jacobian, twist, dq_now, stribeck_velocity)
        resolution = active.resolve(task)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError, ArithmeticError) as exc:
        resolution = Resolution(dq=None, status=Status.FAILED, notes=[f"resolver error: {exc}"])
    elapsed_us = (time.perf_counter_ns() - start) * 1e-3

    status, notes = resolution.status, list(resolution.notes)
    dq = resolution.dq
    if dq is None or not np.all(np.isfinite(dq)):
        if status is not Status.FAILED:
            notes.append("resolver produced non-finite joint velocities")
        status, dq = Status.FAILED, None
    n = np.shape(dq_now)[0]
    if dq is None:
        dq = np.zeros(n)
    if task is not None and task.pinv.damped and status is Status.OK:
        status = Status.DEGRADED
        notes.append(f"near-singular Jacobian (sigma_min={task.pinv.sigma_min:.3g}): damped pseudo-inverse")
    abs_dq = np.abs(dq)
    floor = float(stribeck_velocity) * (1.0 - FLOOR_TOLERANCE)
    residual = float(np.linalg.norm(np.asarray(jacobian) @ dq - np.asarray(twist)))
    diagnostics = Diagnostics(
        task_residual=residual if np.isfinite(residual) else float(np.finfo(float).max),
        sigma_min=task.pinv.sigma_min if task is not None else 0.0,
        damping=task.pinv.damping if task is not None else 0.0,
        min_abs_dq=float(abs_dq.min()) if n else 0.0,
        joints_below_stribeck=tuple(int(i) for i in np.flatnonzero(abs_dq < floor)),
        solve_time_us=elapsed_us,
        notes=tuple(notes),
    )
    return ResolveResult(active.name, dq, status, diagnostics, resolution.details)
