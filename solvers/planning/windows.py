"""Where each candidate's command may go at one step: the plan lane's bounds, for a batch.

One candidate's command at a sample of weight w > 0 is theta_dot = p + zeta n, zeta = w z the
commanded null-space rate (z the planned answer's). The plan lane of the qp
(:func:`solvers.resolvers.qp.planned.planned_choice`) holds zeta to

    slew_window(zeta_now, n, p, theta_dot_now, a_max h, (w box_lo, w box_hi)),

:func:`solvers.resolvers.qp.constraints.slew_window`: the zeta that move every moving joint by at most
a_max h from theta_dot_now (:func:`solvers.resolvers.qp.constraints.slew_bounds`; where the task's
own change leaves none, |zeta - zeta_now| <= a_max h), within the joint limits' box along ker J
(:func:`solvers.band.limit_box`) scaled by w; the nearest box point when the two do not meet.

:func:`windows` computes the same for B candidates at once, with the same floating-point operations
element for element as those scalar functions (tests/solvers/planning/test_windows.py checks
they agree exactly), and says where the bound could not be kept (``slewed`` false: the fallback
of slew_bounds, or the box won) and where the box is empty (the task is infeasible within the
limits there). :func:`braked` then applies the ramp-out bound of :meth:`.problem.PlanProblem.brake`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..band import STILL_JOINT


@dataclass(frozen=True)
class Windows:
    """Per candidate (B,): the zeta interval [lo, hi] (rad/s along n), zeta_now, the box along
    ker J [box_lo, box_hi] (of z, unscaled), ``slewed`` (the slew bound holds everywhere in
    [lo, hi]) and ``feasible`` (the box is not empty)."""

    lo: np.ndarray
    hi: np.ndarray
    zeta_now: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    slewed: np.ndarray
    feasible: np.ndarray


def windows(normals, particulars, commands, lowers, uppers, weight: float, reach: float) -> Windows:
    """The :class:`Windows` of B candidates: (B, n) arrays of n, p, theta_dot_now and the box."""
    moving = np.abs(normals) > STILL_JOINT
    safe = np.where(moving, normals, 1.0)
    zeta_now = np.array([math.fsum(row) for row in (normals * (commands - particulars)).tolist()])
    lo, hi = _interval((commands - reach - particulars) / safe, (commands + reach - particulars) / safe, moving)
    stuck = lo > hi  # the task's own change exceeds the reach: only zeta_now +- reach is bounded
    lo, hi = np.where(stuck, zeta_now - reach, lo), np.where(stuck, zeta_now + reach, hi)
    box_lo, box_hi = _interval((lowers - particulars) / safe, (uppers - particulars) / safe, moving)
    outside = (~moving & ((particulars < lowers) | (particulars > uppers))).any(axis=1)
    box_lo, box_hi = np.where(outside, np.inf, box_lo), np.where(outside, -np.inf, box_hi)
    scaled_lo, scaled_hi = weight * box_lo, weight * box_hi
    below, above = hi < scaled_lo, lo > scaled_hi
    lo_out = np.where(below, scaled_lo, np.where(above, scaled_hi, np.maximum(lo, scaled_lo)))
    hi_out = np.where(below, scaled_lo, np.where(above, scaled_hi, np.minimum(hi, scaled_hi)))
    return Windows(lo_out, hi_out, zeta_now, box_lo, box_hi, ~(stuck | below | above), box_lo <= box_hi)


def _interval(a: np.ndarray, b: np.ndarray, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row, max over the moving joints of min(a, b) and min of max(a, b) (-inf, inf: none)."""
    return (np.where(moving, np.minimum(a, b), -np.inf).max(axis=1),
            np.where(moving, np.maximum(a, b), np.inf).min(axis=1))


def braked(window: Windows, bound_positive: np.ndarray, bound_negative: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[lo, hi] of ``window`` within -bound_negative <= zeta <= bound_positive (the ramp-out
    bound); where that leaves nothing, the point of [lo, hi] nearest 0 (the bound as far as the
    slew allows)."""
    lo = np.maximum(window.lo, -bound_negative)
    hi = np.minimum(window.hi, bound_positive)
    empty = lo > hi
    nearest = np.clip(0.0, window.lo, window.hi)
    return np.where(empty, nearest, lo), np.where(empty, nearest, hi)
