"""The box of the call's constraints as bounds on the joint velocities: the joint limits
(:mod:`solvers.limits`) and any other velocity bound (:data:`..constraints.VELOCITY_BOUNDS`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class JointLimitBounds:
    r"""Bounds :math:`\underline u_i \le u_i \le \bar u_i` per joint, in units of v_s:

    .. math::
        \underline u_i = \max(-\dot\theta_{max,i},\ g (q_{min,i} - q_i) / h) / v_s, \quad
        \bar u_i = \min(\dot\theta_{max,i},\ g (q_{max,i} - q_i) / h) / v_s,

    the velocity limit and the position limit reached within the control period h at gain g
    (:func:`solvers.limits.velocity_bounds`), intersected with any other velocity bound of
    :class:`..constraints.QpConstraints`. Hard in every stage: when they conflict with the
    Stribeck floor, the floor's slack gives way (the limits win); when they conflict with the task,
    the relaxed stage gives the task equality up instead.

    Attributes:
        lower, upper: (n,) scaled bounds; -inf / +inf where a joint has no limit.
    """

    lower: np.ndarray
    upper: np.ndarray

    def contribute(self, qp: StandardQp) -> None:
        qp.tighten_bounds(qp.layout.u, self.lower, self.upper)
