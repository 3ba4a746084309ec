"""Joint limits as velocity bounds, and the safety layer every answer passes through.

A command theta_dot is applied for one control period h, so joint i moves by h theta_dot_i. Its
position limits become velocity bounds (the velocity form of pink's ``ConfigurationLimit``):

    gain (q_min,i - q_i) / h  <=  theta_dot_i  <=  gain (q_max,i - q_i) / h,      0 < gain <= 1,

so a joint heading for a limit covers at most the fraction ``gain`` of the remaining gap per
period and approaches the limit geometrically, never crossing it. Intersected with the velocity
limits ``-v_max,i <= theta_dot_i <= v_max,i`` they give the box ``lower <= theta_dot <= upper`` of
:class:`VelocityBounds`. The box holds 0 whenever q is within its position limits: the zero
command is always safe there. A q outside them has no safe box (the bounds would demand motion):
:attr:`VelocityBounds.outside` names those joints and the state is not solved from.

The safety layer (:func:`scale_into`) for answers that did not take the box into account (pinv,
the paper's GPM, a QP fallback): the largest s in [0, 1] with ``lower <= s theta_dot <= upper``,

    s = min(1, min_{i: theta_dot_i > upper_i} upper_i / theta_dot_i, min_{i: theta_dot_i < lower_i} lower_i / theta_dot_i),

and the command s theta_dot. Uniform scaling keeps the direction, so J (s theta_dot) = s x_dot:
the end effector follows the same path, s times slower. The slack QP takes the box as bounds
instead (:mod:`solvers.resolvers.qp.pieces.joint_limits`), which keeps the task exact whenever it
is feasible within the limits.

Acceleration and torque limits are carried with the robot but not turned into bounds here: one
resolve has no command history and no dynamics to bound them with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .robot import JointLimits

#: Fraction of the gap to a position limit a joint may close per control period (pink's
#: ``ConfigurationLimit`` default, 0.5): the joint halves its distance to the limit every period.
DEFAULT_POSITION_GAIN = 0.5
#: Control period over which a resolve's answer is assumed to be applied when the caller gives
#: none, s: the paper's sampling period t_0 = 0.1 s (section 4.2).
DEFAULT_CONTROL_PERIOD = 0.1


@dataclass(frozen=True, slots=True)
class VelocityBounds:
    """The box ``lower <= theta_dot <= upper`` (rad/s, per joint) the limits allow at one state.

    Attributes:
        lower, upper: bounds (n,), rad/s; +-inf where a joint has neither limit.
        lower_from_position, upper_from_position: (n,) bool: True where the position limit, not
            the velocity limit, gives that side of the box.
        outside: joints whose q is outside its position limits (then the box is not safe and no
            answer should be computed from this state).
        q: the joint angles the box was computed at, rad.
        limits: the limits in force (the robot's, possibly tightened by the request).
    """

    lower: np.ndarray
    upper: np.ndarray
    lower_from_position: np.ndarray
    upper_from_position: np.ndarray
    outside: tuple[int, ...]
    q: np.ndarray
    limits: JointLimits

    def describe(self, joints) -> str:
        """``"joint 2 (velocity limit 0.0524 rad/s), joint 5 (upper position limit)"`` for ``joints``,
        naming which limit gives the bound a joint's command pushed against."""
        return ", ".join(f"joint {i} ({self._which(i)})" for i in joints)

    def _which(self, joint: int) -> str:
        lower_position, upper_position = bool(self.lower_from_position[joint]), bool(self.upper_from_position[joint])
        if lower_position and upper_position:
            return "position limits"
        if lower_position:
            return "lower position limit"
        if upper_position:
            return "upper position limit"
        return f"velocity limit {self.limits.velocity[joint]:.3g} rad/s"

    def outside_note(self) -> str:
        """Why a state outside the position limits is not solved from, naming the joints."""
        limits = self.limits
        parts = [
            f"joint {i}: q = {self.q[i]:.6g} rad outside [{limits.position_lower[i]:.6g}, "
            f"{limits.position_upper[i]:.6g}] rad"
            for i in self.outside
        ]
        return "state outside the joint position limits, not solved from: " + "; ".join(parts)


def velocity_bounds(
    limits: JointLimits, q, control_period: float = DEFAULT_CONTROL_PERIOD, gain: float = DEFAULT_POSITION_GAIN
) -> VelocityBounds:
    """The box the limits allow at joint angles ``q`` (rad) for a command held ``control_period`` s.

    Raises ``ValueError`` naming the argument when ``q`` has the wrong length or is not finite,
    ``control_period`` is not positive and finite, or ``gain`` is outside (0, 1].
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (limits.dof,):
        raise ValueError(f"q must have {limits.dof} entries (one per joint), got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite")
    if not (control_period > 0.0 and math.isfinite(control_period)):
        raise ValueError(f"control_period must be positive and finite, got {control_period!r}")
    if not 0.0 < gain <= 1.0:
        raise ValueError(f"gain must be in (0, 1], got {gain!r}")
    q_min, q_max = np.array(limits.position_lower), np.array(limits.position_upper)
    speed = np.array(limits.velocity)
    outside = tuple(int(i) for i in np.flatnonzero((q < q_min) | (q > q_max)))
    rate = gain / control_period
    position_lower, position_upper = rate * (q_min - q), rate * (q_max - q)  # -inf / +inf: no position limit
    lower_from_position = position_lower > -speed
    upper_from_position = position_upper < speed
    lower = np.where(lower_from_position, position_lower, -speed)
    upper = np.where(upper_from_position, position_upper, speed)
    return VelocityBounds(lower, upper, lower_from_position, upper_from_position, outside, q, limits)


@dataclass(frozen=True, slots=True)
class Scaling:
    """What :func:`scale_into` did.

    Attributes:
        dq: the command within the box, rad/s (``scale * dq`` given, clipped by rounding only).
        scale: the factor s in [0, 1] applied (1: the command was already within the limits).
        limited: joints whose command was outside the box before scaling.
    """

    dq: np.ndarray
    scale: float
    limited: tuple[int, ...]


def scale_into(dq: np.ndarray, bounds: VelocityBounds, rounding: float = 0.0) -> Scaling:
    """The largest uniform scaling of ``dq`` (finite, rad/s) that lies within ``bounds``.

    The box must contain 0 (q within its position limits), so s = 0 always fits. A joint outside
    the box by at most ``rounding`` (rad/s: a bounded solver's answer sitting on a bound to its
    tolerance) is clipped onto it instead and does not count as scaled. After scaling, a clip to
    the box removes the rounding of s * dq_i (a relative 1e-16): the command is within the limits
    exactly.
    """
    lower, upper = bounds.lower, bounds.upper
    above, below = dq > upper, dq < lower
    if not (above.any() or below.any()):
        return Scaling(dq, 1.0, ())
    above &= dq > upper + rounding
    below &= dq < lower - rounding
    if not (above.any() or below.any()):
        return Scaling(np.clip(dq, lower, upper), 1.0, ())
    limited = tuple(int(i) for i in np.flatnonzero(above | below))
    ratios = np.concatenate([upper[above] / dq[above], lower[below] / dq[below]])
    scale = float(min(1.0, max(0.0, ratios.min())))
    return Scaling(np.clip(scale * dq, lower, upper), scale, limited)


def at_bounds(dq: np.ndarray, bounds: VelocityBounds, tolerance: float) -> tuple[int, ...]:
    """Joints whose ``dq_i`` is within ``tolerance`` (rad/s) of a finite side of the box: where a
    bounded answer (the QP's) was held back by a limit."""
    held = (np.abs(dq - bounds.upper) <= tolerance) | (np.abs(dq - bounds.lower) <= tolerance)
    return tuple(int(i) for i in np.flatnonzero(held))
