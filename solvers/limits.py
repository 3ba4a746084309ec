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

The per-joint passes (:func:`velocity_box`, :func:`scale_factor`, :func:`at_bounds`) are written
here in plain Python, the reference, and run compiled: ``solvers._native`` has a twin of each with
the same name, arguments and answers (solvers/native/limits.cpp, tests/solvers/test_twins.py).

Acceleration and torque limits are carried with the robot but not turned into bounds here: one
resolve has no command history and no dynamics to bound them with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _native
from .robot import JointLimits

#: Fraction of the gap to a position limit a joint may close per control period (pink's
#: ``ConfigurationLimit`` default, 0.5): the joint halves its distance to the limit every period.
DEFAULT_POSITION_GAIN = 0.5
#: Control period over which a resolve's answer is assumed to be applied when the caller gives
#: none, s: the paper's sampling period t_0 = 0.1 s (section 4.2).
DEFAULT_CONTROL_PERIOD = 0.1
#: Shortest control period, s (100 kHz, the simulator's too): gain / h must stay finite, or a
#: joint exactly at its limit would get the bound inf * 0 = NaN.
MIN_CONTROL_PERIOD = 1e-5


@dataclass(frozen=True, slots=True)
class VelocityBounds:
    """The box ``lower <= theta_dot <= upper`` (rad/s, per joint) the limits allow at one state.

    Attributes:
        lower, upper: bounds (n,), rad/s; +-inf where a joint has neither limit.
        outside: joints whose q is outside its position limits (then the box is not safe and no
            answer should be computed from this state).
        q: the joint angles the box was computed at, rad.
        limits: the limits in force (the robot's, possibly tightened by the request).
        rate: gain / control period, 1/s (position bound = rate (q_limit - q)).
    """

    lower: np.ndarray
    upper: np.ndarray
    outside: tuple[int, ...]
    q: np.ndarray
    limits: JointLimits
    rate: float

    def describe(self, joints) -> str:
        """``"joint 2 (velocity limit 0.0524 rad/s), joint 5 (upper position limit)"`` for ``joints``,
        naming which limit gives the bound a joint's command pushed against."""
        return ", ".join(f"joint {i} ({self._which(i)})" for i in joints)

    def _which(self, joint: int) -> str:
        limits, q, speed = self.limits, float(self.q[joint]), self.limits.velocity[joint]
        lower_position = self.rate * (limits.position_lower[joint] - q) > -speed
        upper_position = self.rate * (limits.position_upper[joint] - q) < speed
        if lower_position and upper_position:
            return "position limits"
        if lower_position:
            return "lower position limit"
        if upper_position:
            return "upper position limit"
        return f"velocity limit {speed:.3g} rad/s"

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
    q = np.array(q, dtype=float)  # a copy: the box must not change with the caller's q
    if q.shape != (limits.dof,):
        raise ValueError(f"q must have {limits.dof} entries (one per joint), got shape {q.shape}")
    if not (MIN_CONTROL_PERIOD <= control_period < math.inf):
        raise ValueError(f"control_period must be >= {MIN_CONTROL_PERIOD:g} s and finite, got {control_period!r}")
    if not 0.0 < gain <= 1.0:
        raise ValueError(f"gain must be in (0, 1], got {gain!r}")
    rate = gain / control_period
    lower, upper, outside = _native.velocity_box(q, limits.kinematic_rows, rate)
    return VelocityBounds(lower, upper, outside, q, limits, rate)


def velocity_box(q, limits: np.ndarray, rate: float) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """``(lower, upper, outside)``: the box of the module docstring at joint angles ``q`` (rad),
    ``limits`` the (3, n) rows q_min, q_max, v_max (:attr:`JointLimits.kinematic_rows`) and
    ``rate`` = gain / h (1/s); ``outside`` the joints whose q is outside its position limits.
    +-inf position limits give +-inf bounds. Raises ``ValueError`` for a non-finite q.

    The reference of ``solvers._native.velocity_box``.
    """
    lower, upper, outside = [], [], []
    for i, (angle, q_min, q_max, speed) in enumerate(zip(np.asarray(q, dtype=float).tolist(), *limits.tolist())):
        if not q_min <= angle <= q_max:  # also NaN
            if not math.isfinite(angle):
                raise ValueError("q must be finite")
            outside.append(i)
        lower.append(max(rate * (q_min - angle), -speed))
        upper.append(min(rate * (q_max - angle), speed))
    return np.array(lower), np.array(upper), tuple(outside)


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
    scale, limited, clipped = _native.scale_factor(dq, bounds.lower, bounds.upper, rounding)
    if not clipped:
        return Scaling(dq, 1.0, ())
    scale = max(0.0, scale)
    return Scaling(np.clip(scale * dq, bounds.lower, bounds.upper), scale, limited)


def scale_factor(dq, lower, upper, rounding: float) -> tuple[float, tuple[int, ...], bool]:
    """``(scale, limited, clipped)`` of :func:`scale_into`: the smallest ratio bound / dq_i over the
    joints outside ``[lower, upper]`` by more than ``rounding`` (1 when none), those joints, and
    whether any joint was outside the box at all. The reference of ``solvers._native.scale_factor``.
    """
    scale, limited, clipped = 1.0, [], False
    for i, (rate, low, high) in enumerate(zip(np.asarray(dq, dtype=float).tolist(), np.asarray(lower).tolist(),
                                              np.asarray(upper).tolist())):
        if rate > high:
            if rate > high + rounding:
                limited.append(i)
                scale = min(scale, high / rate)
            clipped = True
        elif rate < low:
            if rate < low - rounding:
                limited.append(i)
                scale = min(scale, low / rate)
            clipped = True
    return scale, tuple(limited), clipped


def held_at_bounds(dq: np.ndarray, bounds: VelocityBounds, tolerance: float) -> tuple[tuple[int, ...], bool]:
    """``(held, outside)`` for an answer of a bounded solver (the QP's): :func:`at_bounds` on the
    box of ``bounds``, compiled."""
    return _native.at_bounds(dq, bounds.lower, bounds.upper, tolerance)


def at_bounds(dq, lower, upper, tolerance: float) -> tuple[tuple[int, ...], bool]:
    """``(held, outside)``: the joints whose ``dq_i`` is within ``tolerance`` (rad/s) of a finite
    side of the box ``[lower, upper]`` (held back by a limit), and whether any ``dq_i`` lies
    outside the box by more than ``tolerance``. The reference of ``solvers._native.at_bounds``."""
    held, outside = [], False
    for i, (rate, low, high) in enumerate(zip(np.asarray(dq, dtype=float).tolist(), np.asarray(lower).tolist(),
                                              np.asarray(upper).tolist())):
        if rate > high + tolerance or rate < low - tolerance:
            outside = True
        elif rate >= high - tolerance or rate <= low + tolerance:
            held.append(i)
    return tuple(held), outside


def feasible_task_scale(particular: np.ndarray, null_basis: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest s in [0, 1] for which J theta_dot = s x_dot has a solution in [lower, upper] (rad/s).

    Every solution of the scaled task is ``s p + N z`` (p = J^+ x_dot, N a basis of ker J, J full
    row rank), so s is the linear programme

        maximise s   subject to   lower <= s p + N z <= upper,   0 <= s <= 1,   z free,

    feasible at s = 0 (the box holds 0). For a kernel of dimension k <= 1 (the paper's 6-D task
    on 7 joints) the feasible set is a polygon in (s, z) and the maximum sits at one of its
    vertices: every pair of constraint lines is intersected and the feasible intersection with
    the largest s taken (about 120 pairs for 7 joints, one vectorised pass). Larger kernels go
    to HiGHS (scipy.optimize.linprog). 1.0 when the programme cannot be solved (the caller then
    proceeds unscaled).
    """
    k = null_basis.shape[1]
    finite_upper, finite_lower = np.isfinite(upper), np.isfinite(lower)
    rows = np.hstack([particular[:, None], null_basis])
    # a x <= b with x = [s, z]: the box's finite sides, then s <= 1 and -s <= 0
    a = np.vstack([rows[finite_upper], -rows[finite_lower], np.eye(1, k + 1), -np.eye(1, k + 1)])
    b = np.concatenate([upper[finite_upper], -lower[finite_lower], [1.0, 0.0]])
    if k == 0:  # s alone: s p_i <= b_i
        with np.errstate(divide="ignore", invalid="ignore"):
            caps = np.where(a[:, 0] > 0.0, b / a[:, 0], np.inf)
        return float(min(1.0, max(0.0, caps.min())))
    if k == 1:
        return _polygon_top(a, b)
    # scipy.optimize on first use: only a larger kernel needs the LP, and the import costs about a
    # third of solvers.resolvers' own import time (python -X importtime)
    from scipy.optimize import linprog

    cost = np.zeros(k + 1)
    cost[0] = -1.0
    solution = linprog(cost, A_ub=a, b_ub=b, bounds=[(None, None)] * (k + 1), method="highs")
    if solution.status != 0:
        return 1.0
    return float(min(1.0, max(0.0, solution.x[0])))


def _polygon_top(a: np.ndarray, b: np.ndarray) -> float:
    """max s over the polygon a [s, z] <= b (bounded in s by 0 <= s <= 1, holding s = 0)."""
    first, second = np.triu_indices(a.shape[0], 1)
    a1, a2 = a[first], a[second]
    determinant = a1[:, 0] * a2[:, 1] - a1[:, 1] * a2[:, 0]
    regular = np.abs(determinant) > 1e-300
    a1, a2, det = a1[regular], a2[regular], determinant[regular]
    b1, b2 = b[first][regular], b[second][regular]
    s = (b1 * a2[:, 1] - b2 * a1[:, 1]) / det  # Cramer's rule for the 2 x 2 systems
    z = (a1[:, 0] * b2 - a2[:, 0] * b1) / det
    slack = np.abs(b)[None, :] * 1e-12 + 1e-15
    feasible = np.all(a[None, :, 0] * s[:, None] + a[None, :, 1] * z[:, None] <= b[None, :] + slack, axis=1)
    if not feasible.any():
        return 1.0
    return float(min(1.0, max(0.0, s[feasible].max())))
