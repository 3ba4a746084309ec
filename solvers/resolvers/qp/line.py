"""The paper's case in closed form: a one-dimensional null space, in plain Python floats.

For the 6-D twist task on 7 joints, ker J* is spanned by one unit vector n, and every solution
of J* theta_dot = x_dot is

    theta_dot = p + z n,      p = J*^+ x_dot (eq. 8's particular solution),  z a scalar (rad/s).

Since p is orthogonal to n and |n| = 1, the slack QP (docs/qp.md; :mod:`.problem` has it in
units of v_s) becomes, in rad/s and up to a constant,

    g(z) = 1/2 a z^2 - c z + sum_i [ w_1 v_s e_i+ + 1/2 w_2 (e_i+)^2 ],
    a = 1 + w_c,   c = w_c n^T (theta_dot_now - p),
    e_i = r_i - alpha_i z,   alpha_i = sigma_i n_i,   r_i = v_s (1 + margin) - sigma_i p_i,

(the scaled objective of :mod:`.problem` is g / v_s^2), with the speed limit
|p_i + z n_i| <= dq_max when given. Both stages of the exact penalty are closed forms:

* hard (e_i <= 0 for every i): each floor and each speed limit is an interval for z; intersect
  them and clip the unconstrained minimiser c / a into the result (a convex function of one
  variable).
* slack: g is convex and piecewise quadratic, with a breakpoint z_i = r_i / alpha_i where slack i
  becomes active (for z < z_i when alpha_i > 0, for z > z_i when alpha_i < 0). Sweep the
  breakpoints from the left: on the piece with active set S,
  g'(z) = (a + w_2 sum_S alpha^2) z - (c + sum_S alpha (w_1 v_s + w_2 r)); the first piece whose
  stationary point is not to the right of it holds the minimum (at that point, or at the piece's
  left end, a kink). Then clip to the speed-limit interval.

Why floats: seven joints. A numpy ufunc on a 7-vector costs about 0.5 us of call overhead, a float
operation about 20 ns; one pass over the joints reads the signs (keep policy), the intervals,
c and the breakpoints together. The general path (:func:`.backends.nullspace.solve_nullspace`)
uses :func:`solve_line` too; both are tested against the generic QP solvers.
"""

# The hot loops compare with `if` rather than calling min()/max(): a builtin call costs about
# 60 ns, a comparison about 15 ns, and they run per joint on every request.
# ruff: noqa: PLR1730, FURB136

from __future__ import annotations

import math

import numpy as np

from .problem import Stage
from .signs import ZERO_FRACTION
from .verify import FLOOR_TOLERANCE, RESIDUAL_TOLERANCE, task_residual

#: |n_i| below this: the null space does not move joint i (n is a unit vector; rounding is ~1e-16).
STILL_JOINT = 1e-12
_INF = math.inf
_array = np.array


def solve_line(normal, particular, current, signs, stribeck_velocity: float, parameters, stage=None):
    """The minimiser z (rad/s along ``normal``) of one stage: ``(stage, z, signs)``.

    Arguments are lists of floats (n joints): ``normal`` the unit null vector n (all zeros for a
    square J), ``particular`` p = J^+ x_dot, ``current`` theta_dot_now, ``signs`` sigma, or None
    to read them by the ``keep`` policy in the same pass (:func:`.signs.choose_signs` defines it;
    tests check they agree). ``parameters`` is a :class:`.QpParameters`.

    ``stage`` None: the first feasible of hard and slack (the fast lane); Stage.HARD or
    Stage.SLACK: that stage alone (the backend protocol). ``z`` is None when the stage returned
    is infeasible (for ``stage`` None: slack infeasible, i.e. the speed limit alone cannot be met
    with the task; the relaxed stage is then needed). ``signs`` is the sigma list used.
    """
    vs = stribeck_velocity
    floor = (1.0 + parameters.margin) * vs
    limit = _INF if parameters.dq_max is None else parameters.dq_max
    bounded = limit < _INF
    linear_weight = parameters.slack_linear_weight * vs  # w_1 per rad/s of slack
    quadratic_weight = parameters.slack_quadratic_weight
    keep = signs is None
    given = None if keep else iter(signs)
    chosen = []
    zero = ZERO_FRACTION * vs
    c = 0.0
    lo, hi = -_INF, _INF  # the floors' interval (hard stage)
    box_lo, box_hi = -_INF, _INF  # the speed limit's interval (both stages)
    floors_possible = box_possible = True
    curvature = offset = 0.0  # sum over the slacks active at z -> -inf of alpha^2, alpha (w_1 + w_2 r)
    events = []
    for n_i, p_i, now in zip(normal, particular, current):
        # keep: the sign of theta_dot_now when clear of the band, else of p (+1 when ~0)
        if (now >= vs or (now > -vs and p_i >= -zero)) if keep else next(given) > 0.0:
            chosen.append(1.0)
            alpha, r = n_i, floor - p_i  # sigma_i n_i, floor - sigma_i p_i without the products
        else:
            chosen.append(-1.0)
            alpha, r = -n_i, floor + p_i
        c += n_i * (now - p_i)
        if alpha > STILL_JOINT:  # floor: z >= r / alpha; slack active left of it
            breakpoint_ = r / alpha
            if breakpoint_ > lo:
                lo = breakpoint_
            square, linear = alpha * alpha, alpha * (linear_weight + quadratic_weight * r)
            curvature += square
            offset += linear
            events.append((breakpoint_, -square, -linear))
        elif alpha < -STILL_JOINT:  # floor: z <= r / alpha; slack active right of it
            breakpoint_ = r / alpha
            if breakpoint_ < hi:
                hi = breakpoint_
            events.append((breakpoint_, alpha * alpha, alpha * (linear_weight + quadratic_weight * r)))
        elif r > 0.0:  # a joint the null space cannot move, below its floor: constant slack
            floors_possible = False
        if bounded:
            if n_i > STILL_JOINT:
                low, high = (-limit - p_i) / n_i, (limit - p_i) / n_i
            elif n_i < -STILL_JOINT:
                low, high = (limit - p_i) / n_i, (-limit - p_i) / n_i
            else:
                if not -limit <= p_i <= limit:
                    box_possible = False
                continue
            if low > box_lo:
                box_lo = low
            if high < box_hi:
                box_hi = high
    c *= parameters.continuity_weight
    a = 1.0 + parameters.continuity_weight
    box_possible = box_possible and box_lo <= box_hi
    if stage is not Stage.SLACK:
        if lo < box_lo:
            lo = box_lo
        if hi > box_hi:
            hi = box_hi
        if floors_possible and box_possible and lo <= hi:
            z = c / a
            return Stage.HARD, (lo if z < lo else hi if z > hi else z), chosen
        if stage is Stage.HARD:
            return Stage.HARD, None, chosen
    if not box_possible:
        return Stage.SLACK, None, chosen
    events.sort()
    left = -_INF
    for breakpoint_, d_square, d_linear in events:
        z = (c + offset) / (a + quadratic_weight * curvature)
        if z <= breakpoint_:
            break
        curvature += d_square
        offset += d_linear
        left = breakpoint_
    else:
        z = (c + offset) / (a + quadratic_weight * curvature)
    if z < left:
        z = left
    return Stage.SLACK, (box_lo if z < box_lo else box_hi if z > box_hi else z), chosen


def line_answer(jacobian, twist, normal, particular, current, signs, stage, z: float, stribeck_velocity: float,
                parameters):
    """theta_dot = p + z n, checked, with its slack and objective: ``(dq, slack, objective)``.

    ``dq`` an array (rad/s), ``slack`` a list (rad/s; zero below FLOOR_TOLERANCE v_s, as in the
    general path), ``objective`` the issue's objective in v_s units (:meth:`.SlackQp.objective`,
    constants included). None when the answer fails a
    check of :mod:`.verify` (the same tolerances, done in this one pass over the joints, then the
    task residual through BLAS): a non-finite value, a floor below its reported slack, the speed
    limit, ||J theta_dot - x_dot|| > RESIDUAL_TOLERANCE.
    """
    vs = stribeck_velocity
    tolerance = FLOOR_TOLERANCE * vs
    floor = (1.0 + parameters.margin) * vs
    lowest = floor - tolerance
    limit = _INF if parameters.dq_max is None else parameters.dq_max + tolerance
    dq, slack = [], []
    continuity = total = squares = 0.0
    if stage is Stage.HARD:  # no slack: every floor must hold by itself
        for n_i, p_i, now, sign in zip(normal, particular, current, signs):
            d = p_i + n_i * z
            if not (sign * d >= lowest and -limit <= d <= limit):  # NaN fails too
                return None
            dq.append(d)
            step = d - now
            continuity += step * step
        slack = [0.0] * len(dq)
    else:
        for n_i, p_i, now, sign in zip(normal, particular, current, signs):
            d = p_i + n_i * z
            e = floor - sign * d  # the slack that makes the floor hold
            if not (e <= tolerance):  # active slack (NaN goes here, and fails below)
                total += e
                squares += e * e
            else:  # floor held, or short by rounding only
                e = 0.0
            if not (sign * d + e >= lowest and -limit <= d <= limit):
                return None
            dq.append(d)
            slack.append(e)
            step = d - now
            continuity += step * step
    # |theta_dot - p|^2 = z^2 |n|^2 = z^2: n is a unit singular vector (to rounding, 1e-16).
    objective = (0.5 * z * z + 0.5 * parameters.continuity_weight * continuity
                 + parameters.slack_linear_weight * vs * total
                 + 0.5 * parameters.slack_quadratic_weight * squares) / (vs * vs)
    dq = _array(dq)
    if not task_residual(jacobian, dq, twist) <= RESIDUAL_TOLERANCE:
        return None
    return dq, slack, objective
