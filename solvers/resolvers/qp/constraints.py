"""The slack QP's constraints for one call: the one description every lane and backend reads.

In rad/s, for one :class:`~solvers.resolvers.base.VelocityTask` and its
:class:`~solvers.parameters.QpParameters`:

* **task**   J* theta_dot = x_dot (eq. 4), hard (the relaxed stage alone gives it up);
* **box**    lower_i <= theta_dot_i <= upper_i, hard: every velocity-bound piece of
  :data:`VELOCITY_BOUNDS` intersected (the joint limits' box of :mod:`solvers.limits` by default);
* **floor**  sigma_i theta_dot_i >= f = v_s (1 + margin), soft: slack s_i >= 0 where it cannot hold;
* **slew**   |theta_dot_i - theta_dot_now,i| <= r = max_acceleration x period, when both are known.

Where they conflict the task and the box win, the slew yields to them, and the floor yields to
all three (its slack). On the paper's one-dimensional kernel every solution of the task is
theta_dot = p + z n (p = J*^+ x_dot, n the unit null vector, z in rad/s), and all but the floor
become intervals of z: :meth:`QpConstraints.box_window` and :meth:`QpConstraints.window` (slew
within the box). The closed forms (solvers/native/qp_line.cpp), the ``interval``, ``preview``
and ``plan`` lanes, the relaxation, the null-space backend, the generic backends' pieces
(:mod:`.pieces`) and the verification (:mod:`.verify`) all take these numbers from here.

A new per-joint velocity bound is one function ``(task, parameters) -> (lower, upper) or None``
added to :data:`VELOCITY_BOUNDS`: every lane and backend then honours it. A constraint that is not
a per-joint bound (a coupling between joints) needs its own piece and its own interval on the
line; the one-dimensional lanes are closed forms over the intervals above.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from ... import _native
from ...band import STILL_JOINT, limit_box


def joint_limit_box(task, parameters) -> tuple[np.ndarray, np.ndarray] | None:
    """The joint limits' velocity box carried by the task (:func:`solvers.limits.velocity_bounds`),
    or None when the task carries no limits."""
    bounds = task.bounds
    return None if bounds is None else (bounds.lower, bounds.upper)


#: The per-joint velocity bounds intersected into the box, in order. Each is a function
#: ``(task, parameters) -> (lower, upper)`` ((n,) arrays, rad/s, -inf / inf where a joint has no
#: bound) or None when it bounds nothing for this call.
VELOCITY_BOUNDS: list[Callable] = [joint_limit_box]


@dataclass(slots=True)
class QpConstraints:
    """The constraints of one call (module docstring), in rad/s; read, never changed, by the lanes
    and backends (not frozen: a frozen dataclass's construction costs a microsecond a call more).

    Attributes:
        floor: f = v_s (1 + margin).
        lower, upper: the box (n,) each; None when no piece bounds any joint.
        reach: r = max_acceleration x period; inf when either is not known (no slew bound).
        current: theta_dot_now (n,), the slew's centre.
    """

    floor: float
    lower: np.ndarray | None
    upper: np.ndarray | None
    reach: float
    current: np.ndarray

    @classmethod
    def for_task(cls, task, parameters) -> QpConstraints:
        """Built once per call, from every piece of :data:`VELOCITY_BOUNDS`."""
        lower = upper = None
        for bound in VELOCITY_BOUNDS:
            found = bound(task, parameters)
            if found is None:
                continue
            if lower is None:
                lower, upper = found
            else:
                lower, upper = np.maximum(lower, found[0]), np.minimum(upper, found[1])
        accel, period = parameters.max_acceleration, task.period
        reach = math.inf if accel is None or period is None else accel * period
        return cls(task.stribeck_velocity * (1.0 + parameters.margin), lower, upper, reach, task.dq_now)

    @property
    def limited(self) -> bool:
        """Some joint has a velocity bound."""
        return self.lower is not None

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), -inf / inf where there is none (read-only arrays then, shared)."""
        if self.lower is None:
            return _unbounded(self.current.shape[0])
        return self.lower, self.upper

    def box_window(self, normal, particular) -> tuple[float, float]:
        """The z where every joint of p + z n is within the box (lo > hi: nowhere). Vectors of
        floats (lists or arrays)."""
        if self.lower is None:
            return -math.inf, math.inf
        return limit_box(_floats(normal), _floats(particular), self.upper.tolist(), self.lower.tolist())

    def window(self, normal, particular) -> tuple[float, float]:
        """Where z may be on this call: :func:`line_window` of the box and the slew around
        theta_dot_now, by its compiled twin (``solvers._native.line_window``). Vectors of floats;
        (lo > hi) when the box itself leaves no z."""
        if self.lower is None and math.isinf(self.reach):
            return -math.inf, math.inf
        return _native.line_window(normal, particular, self.current, self.lower, self.upper, self.reach)


def line_window(normal, particular, current, lower, upper, reach: float) -> tuple[float, float]:
    """The z interval the box ``lower <= p + z n <= upper`` leaves (lower and upper None: no box),
    and within it the slew around ``current`` (:func:`slew_window`; reach inf: no slew bound).
    Lists of floats; (lo > hi) when the box leaves no z. The reference of the compiled twin
    ``solvers._native.line_window`` (the same arguments)."""
    box = (-math.inf, math.inf) if lower is None else limit_box(normal, particular, list(upper), list(lower))
    if math.isinf(reach) or box[0] > box[1]:
        return box
    return slew_window(null_coordinate(normal, current, particular), normal, particular, current, reach, box)


def _floats(vector) -> list:
    return vector.tolist() if isinstance(vector, np.ndarray) else vector


@lru_cache(maxsize=8)
def _unbounded(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The box of n joints no bound holds: made once per n (a resolve must not pay for two
    allocations it does not need), read-only since every call shares it."""
    lower, upper = np.full(n, -math.inf), np.full(n, math.inf)
    lower.flags.writeable = upper.flags.writeable = False
    return lower, upper


def null_coordinate(normal, current, particular) -> float:
    """z_now = n . (theta_dot_now - p): where theta_dot_now sits on the line."""
    return math.fsum(n_i * (now - p_i) for n_i, now, p_i in zip(normal, current, particular))


def slew_bounds(z_now: float, normal, particular, current, reach: float) -> tuple[float, float]:
    """The z one call may reach: every joint changes by at most ``reach = a_max h``,
    |p_i + n_i z - theta_dot_now,i| <= reach, an interval of z per moving joint. When the task's
    own change leaves no such z (the particular solution moved by more than reach), the
    null-space coordinate alone is bounded, |z - z_now| <= reach: the slew yields to the task."""
    lo, hi = -math.inf, math.inf
    for n_i, p_i, now in zip(normal, particular, current):
        if abs(n_i) <= STILL_JOINT:
            continue
        a, b = (now - reach - p_i) / n_i, (now + reach - p_i) / n_i
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    if lo > hi:
        lo, hi = z_now - reach, z_now + reach
    return lo, hi


def slew_window(z_now: float, normal, particular, current, reach: float, box: tuple[float, float]) -> tuple[float, float]:
    """:func:`slew_bounds` within the box's z interval ``box``; the nearest point of the box when
    the two do not meet: the slew yields to the box. Lists of floats, rad/s."""
    lo, hi = slew_bounds(z_now, normal, particular, current, reach)
    box_lo, box_hi = box
    if hi < box_lo:
        return box_lo, box_lo
    if lo > box_hi:
        return box_hi, box_hi
    return max(lo, box_lo), min(hi, box_hi)
