"""The ``interval`` sign policy: which band-free stretch of ker J to be in, chosen continuously.

Along a one-dimensional null space every task solution is theta_dot = p + z n (p = J^+ x_dot, n
the unit null vector, z in rad/s). The floors |theta_dot_i| >= v_s (1 + margin) within the box
lower_i <= theta_dot_i <= upper_i leave a union of intervals of z
(:func:`solvers.band.line_intervals`), and fixing the signs sigma picks one of them (the floors of
one sign pattern are convex: one interval, or nothing). ``keep`` picks the pattern of
theta_dot_now, which may name an empty set; this policy picks among the intervals that exist:

1. ``z_now = n . (theta_dot_now - p)``, where the current velocity sits on this step's line;
2. the interval containing z_now, if any: no switch without need;
3. otherwise the nearest interval to z_now (the one with theta_dot_now's own sign pattern when
   two are as near);
4. z = the minimiser of the QP objective (c / a, see :mod:`.line`) clipped into the chosen
   interval and, when ``max_acceleration`` and the call period are known, into
   ``|theta_dot_i - theta_dot_now,i| <= a_max h`` for every joint (:func:`slew`): a switch
   between intervals is then a slew at bounded joint acceleration (the joints passing through
   the band meanwhile report their slack), not a velocity step.

5. the joint limits win over the slew: z is finally clipped into the limits' box (the interval
   lies within it; the slew may start outside after the box moved).

The box (:class:`.constraints.QpConstraints`: the joint limits and any other velocity bound) is
per joint and may be asymmetric (position limits near a stop): the clear set of joint i is
f <= theta_dot_i <= upper_i or lower_i <= theta_dot_i <= -f, f = v_s (1 + margin).

When no band-free interval exists at all, the ``keep`` signs and the slack stage's minimiser
(the smallest floor violations for that pattern) are used, under the same slew bound.

:func:`choose_interval` is the reference, in plain Python floats; the resolver calls its compiled
twin ``solvers._native.choose_interval`` (solvers/native/qp_line.cpp, same arguments, tested
against it) through :func:`interval_for_task`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ... import _native
from ...band import STILL_JOINT, line_intervals
from .constraints import null_coordinate, slew_bounds


@dataclass(frozen=True)
class IntervalChoice:
    """The chosen interval ``(lo, hi)`` of z, the signs of its pattern, z_now and the answer z.

    ``inside``: z lies in the interval (every floor holds); false while slewing towards it.
    ``count``: the number of band-free intervals there were to choose from.
    """

    lo: float
    hi: float
    signs: list
    z_now: float
    z: float
    inside: bool
    count: int


def _point_in(lo: float, hi: float) -> float:
    """A point strictly inside [lo, hi] (which may be unbounded on one side or both)."""
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    if math.isfinite(lo):
        return lo + 1.0
    if math.isfinite(hi):
        return hi - 1.0
    return 0.0


def _distance(z: float, lo: float, hi: float) -> float:
    return lo - z if z < lo else (z - hi if z > hi else 0.0)


def slew(z: float, z_now: float, normal, particular, current, reach: float) -> float:
    """``z`` held to what one call may change (unchanged for reach = inf): clipped into
    :func:`.constraints.slew_bounds`."""
    if math.isinf(reach):
        return z
    lo, hi = slew_bounds(z_now, normal, particular, current, reach)
    return min(max(z, lo), hi)


def choose_interval(normal, particular, current, lower, upper, stribeck_velocity: float, floor: float,
                    continuity_weight: float, reach: float):
    """The :class:`IntervalChoice` of the module docstring, or None when no interval exists.

    ``normal``, ``particular``, ``current`` are lists of floats (n, p, theta_dot_now, rad/s);
    ``lower``, ``upper`` the per-joint speed bounds (rad/s, -inf / inf where none); ``floor``
    v_s (1 + margin); ``continuity_weight`` w_c and ``reach`` = max_acceleration x period (inf:
    no slew bound) as in :class:`~solvers.parameters.QpParameters`.
    """
    band = line_intervals(normal, particular, floor, upper, lower)
    if not band.feasible:
        return None
    z_now = null_coordinate(normal, current, particular)
    own = [now >= stribeck_velocity or (now > -stribeck_velocity and p_i >= 0.0)
           for now, p_i in zip(current, particular)]  # theta_dot_now's side (keep's reading)
    nearest, nearest_distance, kept = None, math.inf, None
    for lo, hi in band.intervals:
        distance = _distance(z_now, lo, hi)
        if distance < nearest_distance:
            nearest, nearest_distance = (lo, hi), distance
        middle = _point_in(lo, hi)
        if [p_i + n_i * middle >= 0.0 for n_i, p_i in zip(normal, particular)] == own:
            kept = (lo, hi, distance)
    lo, hi = nearest
    if kept is not None and kept[2] <= nearest_distance:
        lo, hi = kept[0], kept[1]
    middle = _point_in(lo, hi)
    signs = [1.0 if p_i + n_i * middle >= 0.0 else -1.0 for n_i, p_i in zip(normal, particular)]
    target = continuity_weight * z_now / (1.0 + continuity_weight)  # c / a of the closed form
    z = slew(min(max(target, lo), hi), z_now, normal, particular, current, reach)
    box_lo, box_hi = _box(normal, particular, lower, upper)
    z = min(max(z, box_lo), box_hi)  # the limits win (the chosen interval lies within the box)
    inside = lo <= z <= hi
    return IntervalChoice(lo, hi, signs, z_now, z, inside, len(band.intervals))


def _box(normal, particular, lower, upper) -> tuple[float, float]:
    """The z interval of the speed bounds (the moving joints only; the interval exists, so the
    still joints are within theirs)."""
    lo, hi = -math.inf, math.inf
    for n_i, p_i, m_i, l_i in zip(normal, particular, lower, upper):
        if abs(n_i) <= STILL_JOINT:
            continue
        a, b = (m_i - p_i) / n_i, (l_i - p_i) / n_i
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return lo, hi


def interval_for_task(task, constraints, parameters) -> IntervalChoice | None:
    """:func:`choose_interval` for a :class:`~solvers.resolvers.base.VelocityTask` with a 1-D
    kernel, its :class:`.QpConstraints` and :class:`.QpParameters`, by the compiled twin (the same
    arguments)."""
    lower, upper = constraints.box()
    return _from_kernel(_native.choose_interval(task.pinv.null_vector, task.particular, task.dq_now, lower, upper,
                                                task.stribeck_velocity, constraints.floor,
                                                parameters.continuity_weight, constraints.reach))


def _from_kernel(answer) -> IntervalChoice | None:
    return None if answer is None else IntervalChoice(*answer)
