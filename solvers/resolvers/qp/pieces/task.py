"""The end-effector task: J* theta_dot = x_dot, hard or relaxed by a weighted task slack."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class TaskEquality:
    r"""Equality :math:`J u = \dot x / v_s` (eq. 4 with the commanded twist), or, relaxed,

    .. math:: J u - t = \dot x / v_s, \qquad \text{cost } \tfrac12 w_t \|t\|^2 .

    The relaxed form is always feasible; it is used when J* is (near) singular or when the
    speed limit makes the exact task infeasible, and the answer is then reported ``degraded``.

    Attributes:
        jacobian: J (m, n), rows [v; omega] in inertial axes.
        target: x_dot / v_s (m,).
        slack_weight: w_t > 0, used only when the layout has a task slack t.
    """

    jacobian: np.ndarray
    target: np.ndarray
    slack_weight: float

    def contribute(self, qp: StandardQp) -> None:
        layout = qp.layout
        rows = np.zeros((layout.m, layout.size))
        rows[:, layout.u] = self.jacobian
        if layout.t is not None:
            rows[:, layout.t] = -np.eye(layout.m)
            qp.add_diagonal_cost(layout.t, self.slack_weight)
        qp.add_equality(rows, self.target)
