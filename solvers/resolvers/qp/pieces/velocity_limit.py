"""Joint speed limit |theta_dot_i| <= dq_max."""

from __future__ import annotations

from dataclasses import dataclass

from ..problem import StandardQp


@dataclass(frozen=True)
class VelocityLimit:
    r"""Bounds :math:`-\bar u \le u_i \le \bar u`, :math:`\bar u = \dot\theta_{max} / v_s`.

    Hard in every stage; when it conflicts with the task the equality is relaxed instead.

    Attributes:
        bound: dq_max / v_s (> 0), the same for every joint.
    """

    bound: float

    def contribute(self, qp: StandardQp) -> None:
        qp.tighten_bounds(qp.layout.u, -self.bound, self.bound)
