"""The slew bound on the paper's one-dimensional kernel: what one call may change."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..standard_form import StandardQp


@dataclass(frozen=True)
class SlewWindow:
    r"""Row :math:`z_{lo} \le n^T (u - u_{ref}) v_s \le z_{hi}` in the hard and slack stages.

    On a one-dimensional kernel every task solution is u = u_ref + z n / v_s, and
    :meth:`.QpConstraints.window` gives the z this call may reach: every joint within
    a_max h of theta_dot_now, within the box; where the task's own change needs more, the null
    coordinate alone moves by at most a_max h; where the box needs more, its nearest point (the
    slew yields to the task and the box). The relaxed stage gives the task up and has no such
    line, so the row is not added there.

    Attributes:
        normal: n (n,), the unit null vector.
        reference: u_ref (n,), scaled.
        window: (z_lo, z_hi), rad/s, divided by v_s: the window of z in scaled units.
    """

    normal: np.ndarray
    reference: np.ndarray
    window: tuple[float, float]

    def contribute(self, qp: StandardQp) -> None:
        if qp.layout.t is not None:
            return
        row = np.zeros((1, qp.layout.size))
        row[0, qp.layout.u] = self.normal
        offset = float(self.normal @ self.reference)  # 0 up to rounding: u_ref lies in the row space of J
        qp.add_inequality(row, np.array([self.window[0] + offset]), np.array([self.window[1] + offset]))
