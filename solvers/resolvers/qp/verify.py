"""Independent check of a candidate answer against the constraints, before it is returned.

A backend's "solved" is not trusted: the joint velocities are checked in physical units against
the call's :class:`.constraints.QpConstraints`: the task equality (unless relaxed), the floors
(with the reported slack), the box and, on the 1-D kernel, the slew window. A failed check
rejects the answer and the resolver falls back.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import blas

from ..base import FLOOR_TOLERANCE
from .problem import SlackQp, Stage

#: ||J theta_dot - x_dot|| allowed for an exact-task answer (mixed m/s, rad/s, as the twist).
RESIDUAL_TOLERANCE = 1e-8



def task_residual(jacobian: np.ndarray, dq: np.ndarray, twist: np.ndarray) -> float:
    """||J dq - x_dot|| (NaN or inf when anything is not finite). BLAS dnrm2 rescales as it sums,
    so a residual whose square would overflow is still finite."""
    return blas.dnrm2(jacobian @ dq - twist)


def violations(problem: SlackQp, stage: Stage, dq: np.ndarray, slack: np.ndarray) -> list[str]:
    """Why (dq, slack) is not an acceptable answer of ``stage``; empty when it is.

    ``dq`` and ``slack`` are in rad/s; ``slack`` is all zero for the hard stage.
    """
    task = problem.task
    if dq.shape != (problem.n,) or slack.shape != (problem.n,):
        return [f"wrong shape: dq {dq.shape}, slack {slack.shape}, expected ({problem.n},)"]
    v_s = problem.scale
    tolerance = FLOOR_TOLERANCE * v_s
    residual = task_residual(task.jacobian, dq, task.twist)
    if not math.isfinite(residual):  # NaN or inf anywhere in dq lands here
        return ["non-finite joint velocities or slack"]
    reasons = []
    if stage is not Stage.RELAXED and residual > RESIDUAL_TOLERANCE:
        reasons.append(f"task residual {residual:.3g} > {RESIDUAL_TOLERANCE:g}")
    # seven joints: plain floats are cheaper than numpy reductions; NaN fails every comparison
    floor = problem.floor * v_s - tolerance
    short = [i for i, (d, s, sign) in enumerate(zip(dq.tolist(), slack.tolist(), problem.signs.tolist()))
             if not (sign * d + s >= floor and s >= -tolerance)]
    if short:
        reasons.append(f"floor violated beyond the reported slack (or non-finite slack) at joints {short}")
    outside = outside_joint_limits(problem, dq, tolerance)
    if outside:
        reasons.append(f"dq outside the joint limits at joints {outside}")
    window = None if stage is Stage.RELAXED else problem.slew_window()
    if window is not None:
        z = float(task.pinv.null_vector @ (dq - task.particular))
        if not window[0] - tolerance <= z <= window[1] + tolerance:
            reasons.append(f"null-space coordinate {z:.6g} rad/s outside the slew window [{window[0]:.6g}, {window[1]:.6g}]")
    return reasons


def outside_joint_limits(problem: SlackQp, dq: np.ndarray, tolerance: float) -> list[int]:
    """Joints whose dq_i (rad/s) is outside the joint limits' box by more than ``tolerance``."""
    if problem.joint_lower is None:
        return []
    v_s = problem.scale
    return [i for i, (d, lo, hi) in enumerate(zip(dq.tolist(), problem.joint_lower.tolist(), problem.joint_upper.tolist()))
            if not lo * v_s - tolerance <= d <= hi * v_s + tolerance]
