"""The Stribeck floor |theta_dot_i| >= v_s (1 + margin), on the side sigma_i, with slack."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class StribeckFloor:
    r"""Floor :math:`\sigma_i u_i + s_i \ge 1 + \text{margin}`, :math:`s \ge 0`, in units of v_s,

    with cost :math:`w_1 \sum_i s_i + \tfrac12 w_2 \|s\|^2`. In the ``hard`` stage there is no
    slack and the floor is the bound :math:`u_i \ge 1 + \text{margin}` (sigma_i = +1) or
    :math:`u_i \le -(1 + \text{margin})` (sigma_i = -1).

    Attributes:
        signs: sigma (n,), each +-1 (:mod:`..signs`).
        floor: 1 + margin (the floor in units of v_s).
        linear_weight: w_1 > 0.
        quadratic_weight: w_2 > 0.
    """

    signs: np.ndarray
    floor: float
    linear_weight: float
    quadratic_weight: float

    def contribute(self, qp: StandardQp) -> None:
        layout = qp.layout
        if layout.s is None:
            positive = self.signs > 0
            qp.tighten_bounds(layout.u, np.where(positive, self.floor, -np.inf), np.where(positive, np.inf, -self.floor))
            return
        rows = np.zeros((layout.n, layout.size))
        rows[:, layout.u] = np.diag(self.signs)
        rows[:, layout.s] = np.eye(layout.n)
        qp.add_inequality(rows, np.full(layout.n, self.floor), np.full(layout.n, np.inf))
        qp.tighten_bounds(layout.s, 0.0, np.inf)
        qp.add_linear_cost(layout.s, self.linear_weight)
        qp.add_diagonal_cost(layout.s, self.quadratic_weight)
