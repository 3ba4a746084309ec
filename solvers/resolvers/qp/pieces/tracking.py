"""Tracking term: stay close to the minimum-norm solution."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class ReferenceTracking:
    r"""Cost :math:`\tfrac12 \|u - u_{ref}\|^2`, :math:`u_{ref} = J^+ \dot x / v_s`.

    Under the task equality this equals :math:`\tfrac12\|u\|^2` up to a constant (J^+ x_dot is the
    minimum-norm solution, orthogonal to ker J), so it is the least-velocity objective; it is
    written against u_ref so that the relaxed stage still tracks the (damped) particular solution.

    Attributes:
        reference: u_ref (n,), in units of v_s.
    """

    reference: np.ndarray

    def contribute(self, qp: StandardQp) -> None:
        qp.add_diagonal_cost(qp.layout.u, 1.0, self.reference)
