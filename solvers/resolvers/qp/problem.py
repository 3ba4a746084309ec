"""The slack QP of one velocity task, in scaled variables, assembled from its pieces.

Scaling: every velocity is divided by the Stribeck velocity v_s, so the unknowns are
u = theta_dot / v_s and the floor slack s (also in v_s). The floor then reads
``sigma_i u_i + s_i >= 1 + margin`` whatever v_s is, and a solver tolerance of 1e-9 is 1e-9 v_s
(v_s = 3.5e-3 rad/s is the order of OSQP's and ProxQP's default 1e-3 tolerances, so solving in
rad/s with default settings would be meaningless).

Three stages, tried in order until one is feasible (a two-stage exact penalty):

* ``hard``: floors are hard constraints (they become bounds on u); no slack variables. If this
  is feasible its solution *is* the answer, so the slack is exactly zero whenever a zero-slack
  solution exists for the chosen signs, at any speed (a fixed w_1 cannot promise that: the floor
  multipliers grow with the joint speeds).
* ``slack``: floors with slack s >= 0, penalised by w_1 sum(s) + 1/2 w_2 |s|^2.
* ``relaxed``: the task equality J u = x_dot / v_s also gets a slack t, J u - t = x_dot / v_s,
  penalised by 1/2 w_t |t|^2 (singular J*, or a speed limit that the task cannot respect).

Standard form handed to the generic backends (x = [u; s; t], blocks present per stage):

    minimise 1/2 x^T P x + q^T x   s.t.   A x = b,   g_lo <= G x <= g_hi,   lb <= x <= ub.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..base import VelocityTask
from ...parameters.qp import QpParameters
from .constraints import QpConstraints
from .intervals import interval_for_task
from .pieces import pieces_for
from .signs import choose_signs
from .standard_form import Layout, Stage, StandardQp

__all__ = ["Layout", "SlackQp", "Stage", "StandardQp"]


@dataclass
class SlackQp:
    """One velocity task as a slack QP, in scaled units (velocities / v_s).

    Attributes:
        task: the task (J, x_dot, theta_dot_now, v_s, J^+ and ker J).
        parameters: the resolver's parameters.
        signs: sigma (n,) of +-1.
        scale: v_s, rad/s; physical = scale * scaled.
        jacobian: J (m, n).
        target: x_dot / v_s (m,).
        reference: u_ref = J^+ x_dot / v_s (n,).
        current: u_now = theta_dot_now / v_s (n,).
        floor: 1 + margin (:attr:`.QpConstraints.floor` / v_s).
        joint_lower, joint_upper: the box of :class:`.QpConstraints` (the joint limits and any
            other velocity bound) / v_s, (n,) each, or None when nothing bounds a joint.
        constraints: the call's :class:`.QpConstraints` (rad/s), which the pieces read.
        cache: per-problem memo (standard forms per stage, a backend's precomputations), so that
            the stages and the fallbacks of one resolve share the work.
    """

    task: VelocityTask
    parameters: QpParameters
    signs: np.ndarray
    scale: float
    jacobian: np.ndarray
    target: np.ndarray
    reference: np.ndarray
    current: np.ndarray
    floor: float
    joint_lower: np.ndarray | None = None
    joint_upper: np.ndarray | None = None
    constraints: QpConstraints | None = None
    cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_task(cls, task: VelocityTask, parameters: QpParameters, constraints: QpConstraints | None = None) -> SlackQp:
        """The problem of ``task``; ``constraints`` the call's (built here from the task when None)."""
        scale = task.stribeck_velocity
        if not scale > 0.0:
            raise ValueError(f"stribeck_velocity must be > 0, got {scale!r}")
        if constraints is None:
            constraints = QpConstraints.for_task(task, parameters)
        signs = choose_signs(parameters.sign_policy, task.dq_now, task.particular, scale)
        if parameters.sign_policy == "interval" and task.pinv.null_vector is not None and not task.pinv.damped:
            choice = interval_for_task(task, constraints, parameters)
            if choice is not None:
                signs = np.array(choice.signs)
        return cls(
            task=task,
            parameters=parameters,
            signs=signs,
            scale=scale,
            jacobian=task.jacobian,
            target=task.twist / scale,
            reference=task.particular / scale,
            current=task.dq_now / scale,
            floor=constraints.floor / scale,
            joint_lower=None if constraints.lower is None else constraints.lower / scale,
            joint_upper=None if constraints.upper is None else constraints.upper / scale,
            constraints=constraints,
        )

    def velocity_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds lb <= u <= ub (n,) of every stage: the constraints' box, scaled (+-inf without one)."""
        if self.joint_lower is None:
            return np.full(self.n, -np.inf), np.full(self.n, np.inf)
        return self.joint_lower, self.joint_upper

    @property
    def n(self) -> int:
        return self.jacobian.shape[1]

    def finite(self) -> bool:
        """All data finite (a sum is non-finite iff some term is, or it overflows: both reject)."""
        known = self.cache.get("finite")
        if known is None:
            total = self.jacobian.sum() + self.target.sum() + self.reference.sum() + self.current.sum()
            known = self.cache["finite"] = bool(np.isfinite(total))
        return known

    @property
    def m(self) -> int:
        return self.jacobian.shape[0]

    def slew_window(self) -> tuple[float, float] | None:
        """The interval of z = n . (theta_dot - p) (rad/s) the slew and the box leave on the paper's
        one-dimensional kernel (:meth:`.QpConstraints.window`); None without a slew bound, or on
        another kernel (a slew bound is defined for the 1-D kernel only)."""
        normal = self.task.pinv.null_vector
        if normal is None or self.task.pinv.damped or math.isinf(self.constraints.reach):
            return None
        known = self.cache.get("slew_window")
        if known is None:
            known = self.cache["slew_window"] = self.constraints.window(normal.tolist(), self.task.particular.tolist())
        return known

    def layout(self, stage: Stage) -> Layout:
        return Layout(self.n, self.m, stage)

    def layout_size(self, stage: Stage) -> int:
        """Number of unknowns of ``stage`` (Layout(...).size without building a Layout)."""
        n = self.jacobian.shape[1]
        return n if stage is Stage.HARD else 2 * n if stage is Stage.SLACK else 2 * n + self.jacobian.shape[0]

    def standard_form(self, stage: Stage) -> StandardQp:
        """The stage's standard form, assembled once from the pieces and cached."""
        cached = self.cache.get(stage)
        if cached is None:
            cached = StandardQp.empty(self.layout(stage))
            for piece in pieces_for(self, stage):
                piece.contribute(cached)
            self.cache[stage] = cached
        return cached

    def objective(self, u: np.ndarray, s: np.ndarray | None = None, t: np.ndarray | None = None) -> float:
        """The slack QP's objective at scaled (u, s, t), constants included (so stages compare)."""
        p = self.parameters
        tracking, continuity = u - self.reference, u - self.current
        value = 0.5 * float(tracking @ tracking) + 0.5 * p.continuity_weight * float(continuity @ continuity)
        advanced = p.advanced
        if s is not None:
            value += advanced.slack_linear_weight * float(s.sum()) + 0.5 * advanced.slack_quadratic_weight * float(s @ s)
        if t is not None:
            value += 0.5 * advanced.task_slack_weight * float(t @ t)
        return value
