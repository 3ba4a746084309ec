"""The paper's gradient projection method with the continuous balanced proportional factor.

    theta_dot = J^+ x_dot + k_m (I - J^+ J) grad H                                    (eq. 8)
    H = sum_i 1 / (theta_dot_i^2 - v_s^2)^2                                           (eq. 9)
    k_m = lambda ||J^+ x_dot|| / (||J^+ x_dot + (I - J^+ J) grad H|| + rho)           (eq. 11)

Conventions chosen where the paper is ambiguous (docs/resolvers.md):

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

One home for the equations: :func:`gpm_step` here is the reference, written to be read;
``solvers._native.gpm_step`` (solvers/native/gpm.cpp) is its compiled twin, with the same
arguments and results (the factor as ``_native.GpmFactor``, whose members are :data:`FACTORS`),
tested against it. :class:`GpmResolver` calls the twin, for every kernel dimension.

Expected behaviour, not hidden: H is a barrier on *both* sides of v_s (inside the band it grows
towards the edge, so descending H pushes a slow joint towards 0), and eq. 11 normalises the
null-space term, so this GPM tends to chatter; the simulator's metrics show it.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _native
from ..linalg import vector_norm
from ..parameters.gpm import FACTORS, GpmDetails, GpmParameters
from .task import Resolution, VelocityTask

def performance_index(dq: np.ndarray, stribeck_velocity: float, pole_guard: float = 1e-6):
    """H (eq. 9) and dH/dtheta_dot (n,) at ``dq``, with the pole at |dq_i| = v_s guarded.

        H = sum_i 1 / g_i^2,   dH/dtheta_dot_i = -4 theta_dot_i / g_i^3,   g_i = theta_dot_i^2 - v_s^2,

    where |g_i| is held at least ``pole_guard * v_s^2`` (sign kept; g_i = 0 counts as positive).
    Raises ``ValueError`` when that guard underflows to 0 (v_s below ~1e-154) at a pole: no
    finite H exists there.
    """
    vs2 = stribeck_velocity * stribeck_velocity
    guard = pole_guard * vs2
    h_value = 0.0
    gradient = []
    for rate in dq.tolist():
        gap = _guarded_gap(rate * rate - vs2, guard)
        if gap == 0.0:
            raise ValueError("performance index H (eq. 9) has a pole at theta_dot_now: the pole guard underflows "
                             "for this stribeck_velocity")
        inverse = 1.0 / gap
        inverse_sq = inverse * inverse
        h_value += inverse_sq
        gradient.append(-4.0 * rate * inverse_sq * inverse)
    return h_value, np.array(gradient)


def _guarded_gap(gap: float, guard: float) -> float:
    if -guard < gap < guard:
        return guard if gap >= 0.0 else -guard
    return gap


def scale_factor(factor: str, lambda_: float, rho: float, particular_norm: float, projected_norm: float) -> float:
    """k of eq. 8 for ``factor``, before the gamma gate.

    balanced (eq. 11): lambda |J^+ x_dot| / (|J^+ x_dot + P grad H| + rho), where
    |J^+ x_dot + P grad H|^2 = |J^+ x_dot|^2 + |P grad H|^2 (the two are orthogonal: J^+ x_dot lies
    in the row space of J, also when damped, and P grad H in its kernel);
    sun (eq. 1): lambda |J^+ x_dot| / (|J^+ x_dot| + |P grad H|); constant: lambda.
    A zero denominator (only possible with rho = 0 or a zero task) gives k = 0.
    """
    if factor == "constant":
        return lambda_
    if factor == "sun":
        denominator = particular_norm + projected_norm
    else:
        denominator = math.hypot(particular_norm, projected_norm) + rho
    return lambda_ * particular_norm / denominator if denominator > 0.0 else 0.0


def gpm_step(dq_now, particular, null_rows, stribeck_velocity: float, pole_guard: float, lambda_: float,
             rho: float, factor: str):
    """One step of eqs. 8-11 with the gamma gate: ``(theta_dot, k used, lambda used, gamma, H, |P grad H|)``.

    ``particular`` is J^+ x_dot (n,); ``null_rows`` (k, n) an orthonormal basis of ker J as rows
    (k = 0 for a square J), so the projector of eq. 8 is P = I - J^+ J = N^T N and
    P grad H = N^T (N grad H), |P grad H| = |N grad H|. With grad H at ``dq_now``
    (:func:`performance_index`) and k_m from :func:`scale_factor`, the first-order change of H
    along the step (section 3) is, since P is symmetric and P^2 = P,

        gamma = grad H^T (J^+ x_dot + k_m P grad H - theta_dot_now)
              = grad H^T (J^+ x_dot - theta_dot_now) + k_m |P grad H|^2.

    Only gamma < 0 can lower H: then theta_dot = J^+ x_dot + k_m P grad H (eq. 8); otherwise
    lambda and k are reported as 0 and theta_dot = J^+ x_dot. A NaN gamma (an overflowing
    gradient) compares false and closes the gate as well.

    The reference of ``solvers._native.gpm_step`` (module docstring).
    """
    h_value, gradient = performance_index(dq_now, stribeck_velocity, pole_guard)
    along_null = null_rows @ gradient
    projected_norm = vector_norm(along_null) if along_null.size else 0.0
    k_m = scale_factor(factor, lambda_, rho, vector_norm(particular), projected_norm)
    gamma = float(gradient @ (particular - dq_now)) + k_m * projected_norm * projected_norm
    if gamma < 0.0:
        return particular + k_m * (null_rows.T @ along_null), k_m, lambda_, gamma, h_value, projected_norm
    return particular, 0.0, 0.0, gamma, h_value, projected_norm


class GpmResolver:
    """Gradient projection with the k_m of eq. 11 (or Sun's / a constant factor), gated on gamma
    (:func:`gpm_step`; computed by its compiled twin)."""

    name = "gpm"

    def __init__(self, parameters: GpmParameters | None = None):
        self.parameters = parameters or GpmParameters()
        self._factor = _native.GpmFactor.__members__[self.parameters.factor]

    def scale_factor(self, particular_norm: float, projected_norm: float) -> float:
        """k of eq. 8 for the configured factor, before the gamma gate (:func:`scale_factor`)."""
        p = self.parameters
        return scale_factor(p.factor, p.lambda_, p.rho, particular_norm, projected_norm)

    def resolve(self, task: VelocityTask) -> Resolution:
        p = self.parameters
        dq, k_used, lam_used, gamma, h_value, projected_norm = _native.gpm_step(
            task.dq_now, task.particular, task.pinv.null_rows, task.stribeck_velocity, p.pole_guard, p.lambda_,
            p.rho, self._factor,
        )
        return Resolution(dq=dq, details=GpmDetails(k_m=k_used, lambda_=lam_used, gamma=gamma, H=h_value,
                                                  null_space_gradient_norm=projected_norm, factor=p.factor))
