"""Band-free feasibility: can the task be met with every joint clear of the Stribeck band?

At one state the question is whether any theta_dot exists with

    J theta_dot = x_dot,     floor <= |theta_dot_i| <= limit_i   for every joint i,

floor the Stribeck velocity v_s and limit_i the joint's speed limit (inf when it has none). When
no such theta_dot exists, *some* joint must be in the band whatever the resolver does: this is
the physical floor a resolver's share of samples below v_s is judged against.

Every solution of the task is ``theta_dot = p + N z`` with p = J^+ x_dot (the minimum-norm
solution) and N an orthonormal basis of ker J (k = n - rank columns).

* k = 1 (the 6-D task on a 7-joint arm), exact: joint i is clear of the band on the set
  ``{z : floor <= |p_i + n_i z| <= limit_i}``, two closed intervals of z (one per side), the
  whole line or nothing when n_i ~ 0. The band-free set is their intersection, a union of a few
  intervals; sorting the 4 n endpoints and sweeping them with a counter gives it, and also the
  largest number of joints that can be clear at once (:func:`line_intervals`).
* k = 0 (square J): p is the only solution; it is checked directly.
* k > 1 (e.g. the 3-D position task, k = 4): a tiny mixed-integer LP (:func:`most_clear_joints`,
  scipy's HiGHS ``milp``): binaries choose each joint's side and whether it is left out (in the
  band or beyond its limit), z is free, and the number left out is minimised. With no speed limit
  the answer is closed: a generic direction of ker J moves every movable joint, and far enough
  along it every one of them is clear.

Only velocities are constrained here; joint position limits enter when the caller turns them
into velocity bounds (``limit`` per joint, symmetric).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linalg import minimum_norm_solution

#: |n_i| below this: the null space does not move joint i (n is a unit vector; rounding is ~1e-16).
STILL_JOINT = 1e-12
#: relative tolerance of the clear-of-band test in the batch evaluation (endpoints are evaluated
#: back through p + n z, which rounds to a few ulps of the floor).
_ROUNDING = 1e-9


@dataclass(frozen=True)
class LineBand:
    """The band-free set along a one-dimensional null space (z in rad/s along the unit vector n).

    Attributes:
        intervals: disjoint closed intervals (lo, hi), ascending, where every joint is clear of
            the band and within its limit (lo may be -inf, hi +inf); empty when none exists.
        most_clear: the largest number of joints clear at once for some z (within the limits
            when any z is, see :func:`line_intervals`).
        joints: the number of joints n.
        within_limits: some z keeps every joint within its speed limit.
    """

    intervals: tuple[tuple[float, float], ...]
    most_clear: int
    joints: int
    within_limits: bool = True

    @property
    def feasible(self) -> bool:
        return bool(self.intervals)

    @property
    def fewest_in_band(self) -> int:
        """Joints that must be in the band (or beyond their limit) whatever z is chosen."""
        return self.joints - self.most_clear


def _limits(limit, joints: int) -> np.ndarray:
    """Per-joint speed limits as an array (None -> inf everywhere)."""
    if limit is None:
        return np.full(joints, math.inf)
    values = np.broadcast_to(np.asarray(limit, dtype=float), (joints,)).astype(float)
    if np.any(~(values > 0)):
        raise ValueError(f"limit must be positive (rad/s), got {values.tolist()}")
    return values


def joint_intervals(normal_i: float, particular_i: float, floor: float, limit_i: float, lower_i: float | None = None):
    """Where joint i is clear of the band: a list of closed z intervals, or None for every z.

    ``theta_dot_i = particular_i + normal_i z``; clear means floor <= theta_dot_i <= limit_i
    (positive side) or lower_i <= theta_dot_i <= -floor (negative side), ``lower_i`` -limit_i
    when not given (position limits make the box asymmetric, even one-sided). A joint the null
    space does not move (|normal_i| <= STILL_JOINT) is clear everywhere (None) or nowhere ([]).
    """
    lower_i = -limit_i if lower_i is None else lower_i
    sides = [(low, high) for low, high in ((max(floor, lower_i), limit_i), (lower_i, min(-floor, limit_i)))
             if low <= high]
    if abs(normal_i) <= STILL_JOINT:
        return None if any(low <= particular_i <= high for low, high in sides) else []
    out = []
    for low, high in sides:
        a, b = (low - particular_i) / normal_i, (high - particular_i) / normal_i
        out.append((a, b) if a <= b else (b, a))
    out.sort()
    return out


def limit_box(normal, particular, limits, lowers=None) -> tuple[float, float]:
    """The z interval where every joint of ``p + z n`` is within its speed limits (lo > hi: none).

    Arguments are sequences of floats (n, p, one upper limit per joint, and one lower limit per
    joint, default -limit)."""
    lowers = [-l_i for l_i in limits] if lowers is None else lowers
    lo, hi = -math.inf, math.inf
    for n_i, p_i, l_i, m_i in zip(normal, particular, limits, lowers):
        if abs(n_i) <= STILL_JOINT:
            if not m_i <= p_i <= l_i:
                return math.inf, -math.inf
            continue
        a, b = (m_i - p_i) / n_i, (l_i - p_i) / n_i
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return lo, hi


def _floats(values, joints: int) -> list[float]:
    if isinstance(values, np.ndarray):
        return np.broadcast_to(values.astype(float, copy=False), (joints,)).tolist()
    if isinstance(values, (int, float)):
        return [float(values)] * joints
    return [float(v) for v in values]


def line_intervals(normal, particular, floor: float, limit=None, lower=None) -> LineBand:
    """The band-free set of ``p + z n`` (exact; sort the interval endpoints, sweep a counter).

    ``normal`` the unit vector spanning ker J (all zeros for a square J), ``particular`` p,
    ``floor`` the band edge (rad/s), ``limit`` None, a number or one per joint (rad/s): the upper
    speed bounds; ``lower`` the lower ones (None: -limit; e.g. a joint limits' velocity box).
    ``most_clear`` is taken over the z that keep every joint within its limits; only when no z
    does (the task itself needs more than the limits allow) it is taken over every z, a joint
    beyond its limit counting as not clear.
    """
    # plain floats: this runs once per resolve step of the ``interval`` sign policy, and numpy's
    # per-call overhead on 7-vectors would dominate it
    normal = normal.tolist() if isinstance(normal, np.ndarray) else [float(v) for v in normal]
    particular = particular.tolist() if isinstance(particular, np.ndarray) else [float(v) for v in particular]
    joints = len(normal)
    if limit is None or isinstance(limit, (int, float)):
        limits = [math.inf if limit is None else float(limit)] * joints
        if not limits[0] > 0:
            raise ValueError(f"limit must be positive (rad/s), got {limit!r}")
    elif lower is None:
        limits = _limits(limit, joints).tolist()
    else:
        limits = _floats(limit, joints)
    lowers = [-l_i for l_i in limits] if lower is None else _floats(lower, joints)
    box_lo, box_hi = limit_box(normal, particular, limits, lowers)
    within = box_lo <= box_hi
    events = []  # (z, 0 = opens, 1 = closes): at a tie, opening first keeps touching intervals closed
    always = 0  # joints clear for every z
    for n_i, p_i, l_i, m_i in zip(normal, particular, limits, lowers):
        pieces = joint_intervals(n_i, p_i, floor, l_i, m_i)
        if pieces is None:
            always += 1
            continue
        for lo, hi in pieces:
            if within:
                lo, hi = max(lo, box_lo), min(hi, box_hi)
                if lo > hi:
                    continue
            events.append((lo, 0))
            events.append((hi, 1))
    events.sort()
    needed = joints - always  # every joint not clear everywhere must be covered
    count, best, start, intervals = 0, 0, None, []
    for z, kind in events:
        if kind == 0:
            count += 1
            best = max(best, count)
            if count == needed:
                start = z
        else:
            if count == needed and start is not None:
                intervals.append((start, z))
                start = None
            count -= 1
    if needed == 0 and within:
        intervals = [(box_lo, box_hi)]
    return LineBand(tuple(intervals), always + best, joints, within)


def most_clear_joints(basis, particular, floor: float, limit=None) -> int:
    """The largest number of joints clear of the band at once over ``p + N z`` (N any k >= 0).

    k <= 1 goes through :func:`line_intervals`; k > 1 is the mixed-integer LP of the module
    docstring (with a speed limit) or its closed form (without).
    """
    basis = np.asarray(basis, dtype=float)
    particular = np.asarray(particular, dtype=float)
    joints = particular.shape[0]
    basis = basis.reshape(joints, -1)
    k = basis.shape[1]
    if k <= 1:
        normal = basis[:, 0] if k == 1 else np.zeros(joints)
        return line_intervals(normal, particular, floor, limit).most_clear
    limits = _limits(limit, joints)
    moving = np.linalg.norm(basis, axis=1) > STILL_JOINT
    fixed_clear = (~moving) & (np.abs(particular) >= floor) & (np.abs(particular) <= limits)
    if np.all(np.isinf(limits)):
        return int(np.count_nonzero(moving) + np.count_nonzero(fixed_clear))
    return _milp_most_clear(basis, particular, floor, limits)


def _milp_most_clear(basis: np.ndarray, particular: np.ndarray, floor: float, limits: np.ndarray) -> int:
    """max #clear joints by HiGHS: variables [z (k); y (n) side, 1 = positive; w (n) 1 = not clear].

    Joint i with w_i = 0 must satisfy floor <= sigma_i theta_i <= limit_i on the side y_i chose;
    w_i = 1 frees it. First every joint is held within its limit (as :func:`line_intervals`);
    when that is infeasible, within +-B only, B far beyond any limit and |p| (the big-M
    constants need a box; no optimum needs a speed anywhere near it).
    """
    # scipy.optimize is imported on first use: only a kernel of dimension > 1 needs the MILP, and the
    # import costs about a third of solvers.resolvers' own import time (python -X importtime)
    from scipy.optimize import Bounds, LinearConstraint, milp

    joints, k = basis.shape
    finite = np.isfinite(limits)
    scale = (float(np.max(limits[finite])) if finite.any() else 0.0) + floor + float(np.abs(particular).max())
    box = 1e3 * scale
    cap = np.where(finite, limits, box)
    M = box + floor + cap
    zero = np.zeros((joints, joints))
    eye = np.eye(joints)
    rows = np.vstack([
        np.hstack([basis, zero, zero]),  # -B <= theta <= B
        # y = 1, w = 0:  floor <= theta <= cap
        np.hstack([basis, -M[:, None] * eye, M[:, None] * eye]),  # theta >= floor - M (1 - y) - M w
        np.hstack([basis, M[:, None] * eye, -M[:, None] * eye]),  # theta <= cap + M (1 - y) + M w
        # y = 0, w = 0:  -cap <= theta <= -floor
        np.hstack([basis, -M[:, None] * eye, -M[:, None] * eye]),  # theta <= -floor + M y + M w
        np.hstack([basis, M[:, None] * eye, M[:, None] * eye]),  # theta >= -cap - M y - M w
    ])
    inf = np.full(joints, np.inf)
    cost = np.concatenate([np.zeros(k + joints), np.ones(joints)])
    integrality = np.concatenate([np.zeros(k), np.ones(2 * joints)])
    bounds = Bounds(np.concatenate([np.full(k, -np.inf), np.zeros(2 * joints)]),
                    np.concatenate([np.full(k, np.inf), np.ones(2 * joints)]))
    for reach in (cap, np.full(joints, box)):  # within the limits; else anywhere (always feasible)
        lower = np.concatenate([-reach - particular, floor - M - particular, -inf, -inf, -cap - particular])
        upper = np.concatenate([reach - particular, inf, cap + M - particular, -floor - particular, inf])
        result = milp(cost, constraints=LinearConstraint(rows, lower, upper), integrality=integrality, bounds=bounds)
        if result.x is not None:
            return joints - int(round(result.fun))
    return 0


@dataclass(frozen=True)
class BandFreeCheck:
    """One state's answer. ``feasible``: a band-free theta_dot exists; ``fewest_in_band``: joints
    that must be in the band whatever theta_dot; ``null_dimension`` k; ``intervals`` the band-free
    z intervals when k = 1 (rad/s along ``normal``), else None."""

    feasible: bool
    fewest_in_band: int
    null_dimension: int
    intervals: tuple[tuple[float, float], ...] | None
    normal: np.ndarray | None


def band_free(jacobian, twist, stribeck_velocity: float, limit=None) -> BandFreeCheck:
    """Is there a theta_dot with J theta_dot = x_dot and v_s <= |theta_dot_i| <= limit_i?

    ``jacobian`` J (m, n), ``twist`` x_dot (m,), ``limit`` None, a number or one per joint (rad/s).
    A near-singular J (damped pseudo-inverse) is judged on its exact kernel and the damped
    particular solution, which then only approximately meets the task.
    """
    pinv, particular = minimum_norm_solution(np.asarray(jacobian, dtype=float), np.asarray(twist, dtype=float))
    basis = pinv.null_basis
    k = basis.shape[1]
    if k <= 1:
        normal = basis[:, 0] if k == 1 else np.zeros(particular.shape[0])
        line = line_intervals(normal, particular, stribeck_velocity, limit)
        return BandFreeCheck(line.feasible, line.fewest_in_band, k, line.intervals, normal if k == 1 else None)
    clear = most_clear_joints(basis, particular, stribeck_velocity, limit)
    return BandFreeCheck(clear == particular.shape[0], particular.shape[0] - clear, k, None, None)


def line_most_clear_batch(normals: np.ndarray, particulars: np.ndarray, floor: float, limit=None) -> np.ndarray:
    """:func:`line_intervals`'s ``most_clear`` for many states at once (N, n) -> (N,) ints.

    The same sweep, vectorised over the states: each moving joint's two clear intervals, clipped
    to the limits' box when it is not empty, give 4 n events per state; sorting them (openings
    before closings at a tie) and a running sum give the largest overlap.
    """
    normals = np.asarray(normals, dtype=float)
    particulars = np.asarray(particulars, dtype=float)
    count, joints = normals.shape
    limits = np.broadcast_to(_limits(limit, joints), (count, joints))
    moving = np.abs(normals) > STILL_JOINT
    safe = np.where(moving, normals, 1.0)
    with np.errstate(invalid="ignore"):  # inf - inf where a joint has no limit: masked below
        ends = {edge: (value - particulars) / safe
                for edge, value in (("floor", floor), ("-floor", -floor), ("limit", limits), ("-limit", -limits))}
    # positive side: theta in [floor, limit]; negative side: theta in [-limit, -floor]
    positive = np.sort(np.stack([ends["floor"], ends["limit"]]), axis=0)
    negative = np.sort(np.stack([ends["-limit"], ends["-floor"]]), axis=0)
    box = np.sort(np.stack([ends["-limit"], ends["limit"]]), axis=0)
    box_lo = np.where(moving, box[0], -np.inf).max(axis=1)
    box_hi = np.where(moving, box[1], np.inf).min(axis=1)
    still_speed = np.abs(particulars)
    still_within = np.all(moving | (still_speed <= limits), axis=1)
    within = (box_lo <= box_hi) & still_within
    lo = np.concatenate([positive[0], negative[0]], axis=1)  # (N, 2n)
    hi = np.concatenate([positive[1], negative[1]], axis=1)
    lo = np.where(within[:, None], np.maximum(lo, box_lo[:, None]), lo)
    hi = np.where(within[:, None], np.minimum(hi, box_hi[:, None]), hi)
    possible = moving & (floor <= limits)
    real = np.concatenate([possible, possible], axis=1) & (lo <= hi)
    where = np.concatenate([lo, hi], axis=1)
    kind = np.concatenate([np.zeros_like(lo), np.ones_like(hi)], axis=1)  # 0 opens, 1 closes
    weight = np.concatenate([np.where(real, 1, 0), np.where(real, -1, 0)], axis=1)
    order = np.lexsort((kind, where), axis=-1)
    running = np.cumsum(np.take_along_axis(weight, order, axis=1), axis=1)
    best = running.max(axis=1, initial=0)
    always = np.sum(~moving & (still_speed >= floor) & (still_speed <= limits), axis=1)
    return best + always


def fewest_in_band_series(jacobians: np.ndarray, twists: np.ndarray, dq: np.ndarray, stribeck_velocity,
                          limit=None) -> np.ndarray:
    """Joints that must be in the band at each of N states (J (N, m, n), x_dot (N, m)) -> (N,).

    ``dq`` (N, n) is what a resolver answered there: where it is already clear of the band and
    within the limits, the answer is 0 without solving anything (it is a witness). The rest are
    solved: k = 1 in one vectorised pass (:func:`line_most_clear_batch`), anything else state by
    state (:func:`band_free`).

    ``stribeck_velocity``: one floor, or one per joint v_i. Per-joint floors are solved in the
    floor-scaled rates u_i = theta_dot_i v_min / v_i (as :func:`solvers.resolvers.resolve` does):
    |u_i| >= v_min exactly when |theta_dot_i| >= v_i, with J S u = x_dot, S = diag(v_i / v_min), and
    the speed limits scaled alike, so the count is the same problem's.
    """
    jacobians = np.asarray(jacobians, dtype=float)
    twists = np.asarray(twists, dtype=float)
    dq = np.asarray(dq, dtype=float)
    samples, _, joints = jacobians.shape
    limits = _limits(limit, joints)
    floors = np.asarray(stribeck_velocity, dtype=float)
    if floors.ndim == 1:
        reference = float(floors.min())
        if not np.all(floors == reference):
            scale = floors / reference
            return fewest_in_band_series(jacobians * scale, twists, dq / scale, reference, limits / scale)
        stribeck_velocity = reference
    out = np.zeros(samples, dtype=int)
    speed = np.abs(dq)
    residual = np.linalg.norm(np.einsum("kij,kj->ki", jacobians, dq) - twists, axis=1)
    witnessed = np.all((speed >= stribeck_velocity) & (speed <= limits), axis=1) & (residual <= 1e-8)
    todo = np.flatnonzero(~witnessed)
    normals, particulars, line = [], [], []
    for state in todo.tolist():  # the resolvers' own pseudo-inverse (compiled; a few us each)
        pinv, particular = minimum_norm_solution(jacobians[state], twists[state])
        if pinv.null_vector is not None and not pinv.damped:
            normals.append(pinv.null_vector)
            particulars.append(particular)
            line.append(state)
        else:
            out[state] = band_free(jacobians[state], twists[state], stribeck_velocity, limits).fewest_in_band
    if line:
        out[line] = joints - line_most_clear_batch(np.array(normals), np.array(particulars), stribeck_velocity, limits)
    return out


def slew_limited_floor(normals, particulars, lower, upper, floor: float, reach, counted, start: float = 0.0,
                       grid: int = 8001) -> int:
    """The least number of (joint, counted sample) pairs below ``floor`` along a whole path when
    the null-space coordinate may move by at most ``reach[k]`` per step (dynamic programming).

    The states are a run's, in order: ``normals`` (N, n) unit vectors of a 1-D ker J (their signs
    are aligned here, step to step), ``particulars`` (N, n) p = J^+ x_dot, ``lower``, ``upper``
    (N, n) the speed bounds, rad/s; ``reach`` (N,) rad/s along ker J (e.g. a_max h / max_i |n_i|:
    no joint's null-space motion changes by more than a_max h); ``counted`` (N,) bools, the
    samples that count (the window); ``start``: z at the first state. The answer is on a grid of
    ``grid`` z values over the bounds' range, so an answer is a resolver knowing the whole path
    in advance, moving in steps of at most reach: an estimate of the floor at bounded
    acceleration (the task's own change of p per step is not charged to the slew), not a proof,
    and for these states only. A different null-space motion moves theta and the base
    differently, and with them J*, p and n: the planner (:mod:`solvers.planning`), whose every
    candidate carries its own states, reaches less on the paper path than this estimate on the
    default qp's states (docs/qp.md).
    """
    normals = np.array(normals, dtype=float)
    particulars = np.asarray(particulars, dtype=float)
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    for k in range(1, normals.shape[0]):  # ker J's unit vector is defined up to its sign
        if normals[k] @ normals[k - 1] < 0.0:
            normals[k] = -normals[k]
    boxes = [limit_box(n.tolist(), p.tolist(), u.tolist(), m.tolist())
             for n, p, m, u in zip(normals, particulars, lower, upper)]
    finite = [edge for box in boxes for edge in box if math.isfinite(edge)]
    extent = max([abs(edge) for edge in finite] + [abs(start)]) * 1.01 or 1.0
    z = np.linspace(-extent, extent, grid)
    dz = z[1] - z[0]
    cost = np.where(np.abs(z - start) <= dz / 2, 0.0, np.inf)
    for k in range(normals.shape[0]):
        if k > 0:  # the best cost reachable within reach[k]: a sliding minimum over the grid
            width = int(reach[k] / dz)
            if width > 0:
                cost = sliding_minimum(cost, width)
        speeds = particulars[k][None, :] + z[:, None] * normals[k][None, :]
        outside = ((speeds < lower[k] - 1e-12) | (speeds > upper[k] + 1e-12)).any(axis=1)
        if counted[k]:
            cost = cost + (np.abs(speeds) < floor).sum(axis=1)
        cost[outside] = np.inf
    best = float(cost.min())
    return int(best) if math.isfinite(best) else -1


def sliding_minimum(values: np.ndarray, width: int) -> np.ndarray:
    """min of values[i - width .. i + width] at each i, the window cut at the ends (beyond the grid
    is no better); ``values`` itself when ``width <= 0``."""
    if width <= 0:
        return values
    # scipy.ndimage on first use: a large import (python -X importtime), and only the look-ahead
    # estimates here and the preview policy's Python reference (qp/preview.py) need it
    from scipy.ndimage import minimum_filter1d

    return minimum_filter1d(values, 2 * width + 1, mode="constant", cval=np.inf)
