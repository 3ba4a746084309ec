"""The ``interval`` sign policy: which band-free stretch of ker J to be in, chosen continuously.

Along a one-dimensional null space every task solution is theta_dot = p + z n (p = J^+ x_dot, n
the unit null vector, z in rad/s). The floors v_s (1 + margin) <= |theta_dot_i| <= dq_max leave
a union of intervals of z (:func:`solvers.band.line_intervals`), and fixing the signs sigma picks
one of them (the floors of one sign pattern are convex: one interval, or nothing). ``keep``
picks the pattern of theta_dot_now, which may name an empty set; this policy picks among the
intervals that exist:

1. ``z_now = n . (theta_dot_now - p)``, where the current velocity sits on this step's line;
2. the interval containing z_now, if any: no switch without need;
3. otherwise the nearest interval to z_now, except that the interval with theta_dot_now's own
   sign pattern is kept while it is within ``hysteresis`` (rad/s) of the nearest one, so two
   nearly equidistant intervals do not alternate from step to step;
4. z = the minimiser of the QP objective (c / a, see :mod:`.line`) clipped into the chosen
   interval and, when ``max_acceleration`` and the call period are known, into
   ``|theta_dot_i - theta_dot_now,i| <= a_max h`` for every joint (:func:`slew`): a switch
   between intervals is then a slew at bounded joint acceleration (the joints passing through
   the band meanwhile report their slack), not a velocity step.

When no band-free interval exists at all, the ``keep`` signs and the slack stage's minimiser
(the smallest floor violations for that pattern) are used, under the same slew bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...band import STILL_JOINT, line_intervals


@dataclass(frozen=True)
class IntervalChoice:
    """The chosen interval ``(lo, hi)`` of z, the signs of its pattern, z_now and the answer z.

    ``inside``: z lies in the interval (every floor holds); false while slewing towards it.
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


def slew(z: float, z_now: float, normal, particular, current, parameters, period: float | None) -> float:
    """``z`` held to what max_acceleration x period allows (unchanged without either).

    Every joint may change by at most ``reach = a_max h``: |p_i + n_i z - theta_dot_now,i| <= reach,
    an interval of z per moving joint. When the task's own change leaves no such z (the
    particular solution moved by more than reach), the null-space coordinate alone is bounded,
    |z - z_now| <= reach.
    """
    if parameters.max_acceleration is None or period is None:
        return z
    reach = parameters.max_acceleration * period
    lo, hi = -math.inf, math.inf
    for n_i, p_i, now in zip(normal, particular, current):
        if abs(n_i) <= STILL_JOINT:
            continue
        a, b = (now - reach - p_i) / n_i, (now + reach - p_i) / n_i
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    if lo > hi:
        lo, hi = z_now - reach, z_now + reach
    return min(max(z, lo), hi)


def null_coordinate(normal, current, particular) -> float:
    """z_now = n . (theta_dot_now - p)."""
    return math.fsum(n_i * (now - p_i) for n_i, now, p_i in zip(normal, current, particular))


def choose_interval(normal, particular, current, stribeck_velocity: float, parameters, period: float | None):
    """The :class:`IntervalChoice` of the module docstring, or None when no interval exists.

    ``normal``, ``particular``, ``current`` are lists of floats (n, p, theta_dot_now);
    ``parameters`` a :class:`.QpParameters`; ``period`` the time since the previous call, s.
    """
    floor = stribeck_velocity * (1.0 + parameters.margin)
    band = line_intervals(normal, particular, floor, parameters.dq_max)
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
    if kept is not None and kept[2] <= nearest_distance + parameters.hysteresis:
        lo, hi = kept[0], kept[1]
    middle = _point_in(lo, hi)
    signs = [1.0 if p_i + n_i * middle >= 0.0 else -1.0 for n_i, p_i in zip(normal, particular)]
    weight = parameters.continuity_weight
    target = weight * z_now / (1.0 + weight)  # c / a of the closed form (n . (now - p) = z_now)
    z = slew(min(max(target, lo), hi), z_now, normal, particular, current, parameters, period)
    inside = lo <= z <= hi
    return IntervalChoice(lo, hi, signs, z_now, z, inside, len(band.intervals))
