"""Independent check of a candidate answer against the constraints, before it is returned.

A backend's "solved" is not trusted: the joint velocities are checked in physical units against
the task equality (unless relaxed), the floors (with the reported slack) and the speed limit. A
failed check rejects the answer and the resolver falls back.
"""

from __future__ import annotations

import math

import numpy as np

from .problem import SlackQp, Stage

#: ||J theta_dot - x_dot|| allowed for an exact-task answer (mixed m/s, rad/s, as the twist).
RESIDUAL_TOLERANCE = 1e-8
#: floor and limit violations allowed, as a fraction of v_s (base.FLOOR_TOLERANCE's order).
FLOOR_TOLERANCE = 1e-6


def violations(problem: SlackQp, stage: Stage, dq: np.ndarray, slack: np.ndarray) -> list[str]:
    """Why (dq, slack) is not an acceptable answer of ``stage``; empty when it is.

    ``dq`` and ``slack`` are in rad/s; ``slack`` is all zero for the hard stage.
    """
    task = problem.task
    if dq.shape != (problem.n,) or slack.shape != (problem.n,):
        return [f"wrong shape: dq {dq.shape}, slack {slack.shape}, expected ({problem.n},)"]
    v_s = problem.scale
    tolerance = FLOOR_TOLERANCE * v_s
    error = task.jacobian @ dq - task.twist
    residual = math.sqrt(float(error @ error))
    shortfall = problem.floor * v_s - (problem.signs * dq + slack)
    worst_floor, least_slack = float(shortfall.max()), float(slack.min())
    # NaN anywhere in dq or slack propagates into these reductions
    if not (math.isfinite(residual) and math.isfinite(worst_floor) and math.isfinite(least_slack)):
        return ["non-finite joint velocities or slack"]
    reasons = []
    if stage is not Stage.RELAXED and residual > RESIDUAL_TOLERANCE:
        reasons.append(f"task residual {residual:.3g} > {RESIDUAL_TOLERANCE:g}")
    if worst_floor > tolerance or least_slack < -tolerance:
        joints = np.flatnonzero((shortfall > tolerance) | (slack < -tolerance)).tolist()
        reasons.append(f"floor violated beyond the reported slack at joints {joints}")
    if problem.bound is not None:
        limit = problem.parameters.dq_max + tolerance
        if float(np.abs(dq).max()) > limit:
            reasons.append(f"|dq| exceeds dq_max at joints {np.flatnonzero(np.abs(dq) > limit).tolist()}")
    return reasons
