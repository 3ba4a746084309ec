"""Per-joint limits of an arm (position, velocity, acceleration, torque) and how a request tightens them."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import RobotDescriptionError

#: The kinds of joint limit, in the order and with the names of the wire's ``limits`` block.
LIMIT_KINDS = ("position_lower", "position_upper", "velocity", "acceleration", "torque")


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of an arm, SI: rad, rad/s, rad/s^2, N m; +-inf where a joint has none.

    Attributes:
        position_lower, position_upper: q_min <= q <= q_max, rad (-inf / +inf: no position limit,
            e.g. a continuous joint).
        velocity: |theta_dot_i| <= velocity_i, rad/s (> 0).
        acceleration: |theta_ddot_i| <= acceleration_i, rad/s^2 (> 0); carried, not enforced by
            the resolvers (a single resolve has no command history to bound it with).
        torque: |tau_i| <= torque_i, N m (> 0); carried, not enforced (needs the dynamics).

    Raises :class:`RobotDescriptionError` naming the kind and joint when a value is NaN, a lower
    limit exceeds its upper one, or a rate/torque limit is not positive.
    """

    position_lower: tuple[float, ...]
    position_upper: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    torque: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.position_lower)
        for kind in LIMIT_KINDS:
            values = tuple(float(v) for v in getattr(self, kind))
            object.__setattr__(self, kind, values)
            if len(values) != n:
                raise RobotDescriptionError(f"limits.{kind} must have {n} entries, got {len(values)}")
            for i, value in enumerate(values):
                if math.isnan(value):
                    raise RobotDescriptionError(f"limits.{kind}[{i}] must be a number, got NaN")
                if kind in ("velocity", "acceleration", "torque") and not value > 0.0:
                    raise RobotDescriptionError(f"limits.{kind}[{i}] must be > 0, got {value!r}")
        for i, (lower, upper) in enumerate(zip(self.position_lower, self.position_upper)):
            if not lower <= upper or lower == math.inf or upper == -math.inf:
                raise RobotDescriptionError(
                    f"limits.position_lower[{i}] = {lower!r} must not exceed limits.position_upper[{i}] = {upper!r}"
                )

    @classmethod
    def unlimited(cls, dof: int) -> "JointLimits":
        """No limit of any kind on ``dof`` joints."""
        return cls((-math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof)

    @property
    def dof(self) -> int:
        return len(self.position_lower)

    @functools.cached_property
    def kinematic_rows(self) -> np.ndarray:
        """``[position_lower; position_upper; velocity]`` as one (3, n) array, made once (read-only):
        the limits the velocity box is built from (:func:`solvers.limits.velocity_bounds`)."""
        rows = np.array([self.position_lower, self.position_upper, self.velocity])
        rows.flags.writeable = False
        return rows

    def tightened(self, changes: dict[str, list[float] | tuple[float, ...] | None]) -> "JointLimits":
        """These limits with some kinds replaced by tighter per-joint values (never looser).

        ``changes`` maps a kind of :data:`LIMIT_KINDS` to n values (None leaves the kind as it is).
        Raises :class:`LimitLooseningError` naming the kind and joint when a value would loosen a
        limit (a lower position limit below the robot's, any other above it), and
        :class:`RobotDescriptionError` for a wrong length or an inconsistent result.
        """
        values = {kind: getattr(self, kind) for kind in LIMIT_KINDS}
        for kind, new in changes.items():
            if new is None:
                continue
            if kind not in values:
                raise RobotDescriptionError(f"unknown limit kind {kind!r}; one of {', '.join(LIMIT_KINDS)}")
            new = tuple(float(v) for v in new)
            if len(new) != self.dof:
                raise RobotDescriptionError(f"limits.{kind} must have {self.dof} entries, got {len(new)}")
            for i, (old, value) in enumerate(zip(values[kind], new)):
                looser = value < old if kind == "position_lower" else value > old
                if looser:
                    raise LimitLooseningError(kind, i, value, old)
            values[kind] = new
        return JointLimits(**values)


class LimitLooseningError(RobotDescriptionError):
    """A requested limit is looser than the robot's: a request may only tighten limits."""

    def __init__(self, kind: str, joint: int, requested: float, robot_value: float):
        bound = "below" if kind == "position_lower" else "above"
        super().__init__(
            f"{kind}[{joint}] = {requested!r} is {bound} the robot's limit {robot_value!r}: "
            "a request may tighten the robot's limits, never loosen them"
        )
        self.kind, self.joint = kind, joint
