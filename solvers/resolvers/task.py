"""What a resolver is given and what it returns: the task, the resolution, the status, the protocol.

Every resolver answers the same question at one instant: given the task Jacobian ``J`` (J* of
eq. 4, or its position rows for a 3-D task), the commanded twist ``x_dot`` (inertial frame), the
current joint velocities ``theta_dot_now`` and the Stribeck velocity ``v_s``, return ``theta_dot``
with ``J theta_dot = x_dot`` and, depending on the resolver, the joints kept out of
``|theta_dot_i| < v_s``. These types are what a resolver module imports; :mod:`.base` runs a
resolver (:func:`~.base.resolve`) and adds what every caller needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from ..limits import VelocityBounds
from ..linalg import minimum_norm_solution
from ..parameters.notes import Note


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
        period: time since the previous call of this sequence, s, when the caller knows it (the
            simulator's control period); None otherwise.
        bounds: the joint limits as a velocity box (:mod:`solvers.limits`), or None. A resolver
            may take them into account (the QP does); :func:`~.base.resolve` enforces them on every answer.
        preview: what the caller of a task sequence knows ahead (the qp's ``preview`` policy,
            :class:`~.qp.preview.PathPreview`), or None (a one-step caller: /v1/resolve).

    Raises ``ValueError`` naming the argument when shapes disagree or v_s is not positive.
    """

    __slots__ = ("jacobian", "twist", "dq_now", "stribeck_velocity", "pinv", "particular", "period", "bounds",
                 "preview")

    def __init__(
        self,
        jacobian,
        twist,
        dq_now,
        stribeck_velocity: float,
        period: float | None = None,
        bounds: VelocityBounds | None = None,
        preview=None,
    ):
        self.jacobian = jacobian = np.asarray(jacobian, dtype=float)
        self.twist = twist = np.asarray(twist, dtype=float)
        self.dq_now = dq_now = np.asarray(dq_now, dtype=float)
        self.stribeck_velocity = stribeck_velocity = float(stribeck_velocity)
        if jacobian.ndim != 2:
            raise ValueError(f"jacobian must be a 2-D (m, n) matrix, got shape {jacobian.shape}")
        rows, cols = jacobian.shape
        if twist.shape != (rows,):
            raise ValueError(f"twist must have {rows} entries (one per Jacobian row), got shape {twist.shape}")
        if dq_now.shape != (cols,):
            raise ValueError(f"dq_now must have {cols} entries (one per joint), got shape {dq_now.shape}")
        if not (stribeck_velocity > 0.0 and stribeck_velocity < math.inf):
            raise ValueError(f"stribeck_velocity must be positive and finite, got {stribeck_velocity}")
        if bounds is not None and bounds.lower.shape != (cols,):
            raise ValueError(f"bounds must have {cols} entries (one per joint), got shape {bounds.lower.shape}")
        self.bounds = bounds
        self.pinv, self.particular = minimum_norm_solution(jacobian, twist)
        self.period = period
        self.preview = preview

    @property
    def dof(self) -> int:
        return self.jacobian.shape[1]


@dataclass
class Resolution:
    """What a resolver returns: joint velocities, its own status and its specific details.

    ``details`` is an instance of the resolver's registered details dataclass
    (:class:`~solvers.parameters.ResolverSpec`), or None when it has none (pinv, a failure before it ran).
    """

    dq: np.ndarray
    status: Status = Status.OK
    details: Any = None
    notes: list[Note] = field(default_factory=list)
    #: joints a limit held back (a bounded resolver's active bounds); ``resolve`` adds its own
    limited: tuple[int, ...] = ()
    #: factor a bounded resolver applied to the twist to make it feasible within the limits
    limit_scale: float = 1.0


class Resolver(Protocol):
    """A redundancy resolver selected by ``name``."""

    name: str

    def resolve(self, task: VelocityTask) -> Resolution: ...
