"""The paper's gradient projection method with the continuous balanced proportional factor.

    theta_dot = J^+ x_dot + k_m (I - J^+ J) grad H                                    (eq. 8)
    H = sum_i 1 / (theta_dot_i^2 - v_s^2)^2                                           (eq. 9)
    k_m = lambda ||J^+ x_dot|| / (||J^+ x_dot + (I - J^+ J) grad H|| + rho)           (eq. 11)

Conventions chosen where the paper is ambiguous (docs/paper-choices.md):

* eq. 10 writes dH/dtheta but H is a function of joint *velocities*; grad H is taken as
  dH/dtheta_dot evaluated at ``theta_dot_now``: dH/dtheta_dot_i = -4 theta_dot_i / (theta_dot_i^2 - v_s^2)^3.
  The pole at |theta_dot_i| = v_s is guarded: |theta_dot_i^2 - v_s^2| is held at least
  ``pole_guard * v_s^2`` (sign kept), so H and grad H stay finite.
* ``lambda`` is signed. H is to be minimised, so the default is negative (-1): the null-space term
  then descends H, with a magnitude of about ``|lambda| ||J^+ x_dot||`` whatever H's size.
* gamma = dH/dt|min is read as the first-order change of H along the step,
  gamma = grad H^T (theta_dot_candidate - theta_dot_now); when gamma >= 0 the step cannot lower H,
  lambda is set to 0 and theta_dot = J^+ x_dot.

For A/B the factors the paper argues against are offered too: ``constant`` (k = lambda) and
``sun``, Sun's k_c = lambda ||J^+ x_dot|| / (||J^+ x_dot|| + ||(I - J^+ J) grad H||) (eq. 1).

Expected behaviour, not hidden: H is a barrier on *both* sides of v_s (inside the band it grows
towards the edge, so descending H pushes a slow joint towards 0), and eq. 11 normalises the
null-space term, so this GPM tends to chatter; the simulator's metrics show it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .base import Resolution, VelocityTask

Factor = Literal["balanced", "sun", "constant"]


@dataclass(frozen=True)
class GpmParameters:
    """Parameters of eqs. 8-11.

    Attributes:
        lambda_: amplification factor lambda (signed; negative descends H), dimensionless for
            ``balanced`` and ``sun``; for ``constant`` it is k itself, in (rad/s) per unit of grad H.
        rho: the constant rational factor of eq. 11 (paper: 1e-4), rad/s.
        factor: ``balanced`` (eq. 11), ``sun`` (eq. 1) or ``constant``.
        pole_guard: relative guard on |theta_dot_i^2 - v_s^2| near the pole of eq. 9.
    """

    lambda_: float = -1.0
    rho: float = 1e-4
    factor: Factor = "balanced"
    pole_guard: float = 1e-6


def performance_index(dq: np.ndarray, stribeck_velocity: float, pole_guard: float = 1e-6):
    """H (eq. 9) and dH/dtheta_dot at ``dq``, with the pole at |dq_i| = v_s guarded."""
    vs2 = stribeck_velocity * stribeck_velocity
    gap = dq * dq - vs2
    floor = pole_guard * vs2
    gap = np.where(np.abs(gap) < floor, np.copysign(floor, gap), gap)
    inv = 1.0 / gap
    inv2 = inv * inv
    return float(inv2.sum()), -4.0 * dq * inv2 * inv


class GpmResolver:
    """Gradient projection with the k_m of eq. 11 (or Sun's / a constant factor), gated on gamma."""

    name = "gpm"

    def __init__(self, parameters: GpmParameters | None = None):
        self.parameters = parameters or GpmParameters()

    def _factor(self, particular: np.ndarray, projected: np.ndarray, lam: float) -> float:
        p = self.parameters
        if p.factor == "constant":
            return lam
        norm_particular = float(np.linalg.norm(particular))
        if p.factor == "sun":
            denom = norm_particular + float(np.linalg.norm(projected))
            return lam * norm_particular / denom if denom > 0.0 else 0.0
        return lam * norm_particular / (float(np.linalg.norm(particular + projected)) + p.rho)

    def resolve(self, task: VelocityTask) -> Resolution:
        p = self.parameters
        h_value, gradient = performance_index(task.dq_now, task.stribeck_velocity, p.pole_guard)
        projected = task.pinv.null_projection(gradient)
        particular = task.particular
        k_m = self._factor(particular, projected, p.lambda_)
        candidate = particular + k_m * projected
        gamma = float(gradient @ (candidate - task.dq_now))
        if not np.isfinite(gamma) or gamma >= 0.0:
            lam_used, k_used, dq = 0.0, 0.0, particular.copy()
        else:
            lam_used, k_used, dq = p.lambda_, k_m, candidate
        return Resolution(
            dq=dq,
            details={
                "k_m": k_used,
                "lambda": lam_used,
                "gamma": gamma,
                "H": h_value,
                "null_space_gradient_norm": float(np.linalg.norm(projected)),
                "factor": p.factor,
            },
        )
