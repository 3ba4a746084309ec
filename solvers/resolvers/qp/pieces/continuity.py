"""Continuity term: do not jump away from the current joint velocities."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class ContinuityTerm:
    r"""Cost :math:`\tfrac12 w_c \|u - u_{now}\|^2`.

    Within the null space this pulls the solution towards theta_dot_now, which removes the velocity
    jumps a pure least-norm objective makes when the active floor set changes; it never competes
    with a floor, which stays a constraint.

    Attributes:
        current: u_now = theta_dot_now / v_s (n,).
        weight: w_c >= 0 (dimensionless, relative to the tracking term).
    """

    current: np.ndarray
    weight: float

    def contribute(self, qp: StandardQp) -> None:
        if self.weight > 0.0:
            qp.add_diagonal_cost(qp.layout.u, self.weight, self.current)
