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

Expected behaviour, not hidden: H is a barrier on *both* sides of v_s (inside the band it grows
towards the edge, so descending H pushes a slow joint towards 0), and eq. 11 normalises the
null-space term, so this GPM tends to chatter; the simulator's metrics show it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from .. import _native
from ..linalg import vector_norm
from .base import Resolution, VelocityTask

Factor = Literal["balanced", "sun", "constant"]
FACTORS: tuple[str, ...] = get_args(Factor)


@dataclass(frozen=True)
class GpmParameters:
    """Parameters of eqs. 8-11.

    Attributes:
        lambda_: amplification factor lambda (signed; negative descends H), dimensionless for
            ``balanced`` and ``sun``; for ``constant`` it is k itself, in (rad/s) per unit of
            grad H ((rad/s)^-5), so it must be tiny (grad H is ~1e11 near 2 v_s for v_s = 0.2 deg/s).
        rho: the constant rational factor of eq. 11 (paper: 1e-4), rad/s; keeps k_m finite.
        factor: ``balanced`` (eq. 11), ``sun`` (eq. 1) or ``constant``.
        pole_guard: relative guard on |theta_dot_i^2 - v_s^2| near the pole of eq. 9: the gap is
            held at least ``pole_guard * v_s^2`` in magnitude, 0 < pole_guard < 1.

    Raises ``ValueError`` naming the field when a value is out of range.
    """

    lambda_: float = -1.0
    rho: float = 1e-4
    factor: Factor = "balanced"
    pole_guard: float = 1e-6

    def __post_init__(self) -> None:
        if not math.isfinite(self.lambda_):
            raise ValueError(f"lambda_ must be finite, got {self.lambda_}")
        if not (math.isfinite(self.rho) and self.rho >= 0.0):
            raise ValueError(f"rho must be finite and >= 0, got {self.rho}")
        if self.factor not in FACTORS:
            raise ValueError(f"factor must be one of {', '.join(FACTORS)}, got {self.factor!r}")
        if not 0.0 < self.pole_guard < 1.0:
            raise ValueError(f"pole_guard must be in (0, 1), got {self.pole_guard}")


@dataclass(slots=True)
class GpmDetails:
    """What the gradient projection did (eqs. 8-11), in ``Resolution.details``.

    Attributes:
        k_m: proportional factor used (0 when gated off by gamma).
        lambda_: amplification factor used (0 when gamma >= 0); ``lambda`` on the wire.
        gamma: motion optimisation parameter, the first-order change of H along the step.
        H: performance index of eq. 9 at theta_dot_now, (rad/s)^-4.
        null_space_gradient_norm: ||(I - J^+ J) grad H||.
        factor: proportional factor kind (``balanced``, ``sun`` or ``constant``).
    """

    k_m: float
    lambda_: float
    gamma: float
    H: float
    null_space_gradient_norm: float
    factor: str


def performance_index(dq: np.ndarray, stribeck_velocity: float, pole_guard: float = 1e-6):
    """H (eq. 9) and dH/dtheta_dot (n,) at ``dq``, with the pole at |dq_i| = v_s guarded.

        H = sum_i 1 / g_i^2,   dH/dtheta_dot_i = -4 theta_dot_i / g_i^3,   g_i = theta_dot_i^2 - v_s^2,

    where |g_i| is held at least ``pole_guard * v_s^2`` (sign kept; g_i = 0 counts as positive).
    """
    vs2 = stribeck_velocity * stribeck_velocity
    guard = pole_guard * vs2
    h_value = 0.0
    gradient = []
    for rate in dq.tolist():
        inverse = 1.0 / _guarded_gap(rate * rate - vs2, guard)
        inverse_sq = inverse * inverse
        h_value += inverse_sq
        gradient.append(-4.0 * rate * inverse_sq * inverse)
    return h_value, np.array(gradient)


def _guarded_gap(gap: float, guard: float) -> float:
    if -guard < gap < guard:
        return guard if gap >= 0.0 else -guard
    return gap


class GpmResolver:
    """Gradient projection with the k_m of eq. 11 (or Sun's / a constant factor), gated on gamma.

    Two exact identities keep the step cheap: J^+ x_dot lies in the row space of J (also when
    damped: it is a combination of the leading right singular vectors) and P grad H in its
    kernel, so

        |J^+ x_dot + P grad H|^2 = |J^+ x_dot|^2 + |P grad H|^2,
        gamma = grad H^T (J^+ x_dot - theta_dot_now) + k |P grad H|^2     (P symmetric, P^2 = P).
    """

    name = "gpm"

    def __init__(self, parameters: GpmParameters | None = None):
        self.parameters = parameters or GpmParameters()

    def scale_factor(self, particular_norm: float, projected_norm: float) -> float:
        """k of eq. 8 for the configured factor, before the gamma gate.

        balanced (eq. 11): lambda |J^+ x_dot| / (|J^+ x_dot + P grad H| + rho);
        sun (eq. 1): lambda |J^+ x_dot| / (|J^+ x_dot| + |P grad H|); constant: lambda.
        A zero denominator (only possible with rho = 0 or a zero task) gives k = 0.
        """
        p = self.parameters
        if p.factor == "constant":
            return p.lambda_
        if p.factor == "sun":
            denominator = particular_norm + projected_norm
        else:
            denominator = math.hypot(particular_norm, projected_norm) + p.rho
        return p.lambda_ * particular_norm / denominator if denominator > 0.0 else 0.0

    def resolve(self, task: VelocityTask) -> Resolution:
        p = self.parameters
        particular = task.particular
        null_vector = task.pinv.null_vector
        if null_vector is not None:
            # The paper's case, one compiled call (solvers/native/kernel.cpp, gpm_line): with a unit
            # null vector n, P grad H = (n . grad H) n and |P grad H| = |n . grad H|, so the
            # gradient itself is never formed; the factor, gate and step are the code below.
            dq, k_used, lam_used, gamma, h_value, projected_norm = _gpm_line(
                task.dq_now, particular, null_vector, task.stribeck_velocity, p.pole_guard, p.lambda_, p.rho,
                _FACTOR_CODES[p.factor],
            )
        else:  # kernel of another dimension (a 3-D task, or a square/tall J)
            h_value, gradient = performance_index(task.dq_now, task.stribeck_velocity, p.pole_guard)
            projected = task.pinv.null_projection(gradient)
            projected_norm = vector_norm(projected)
            along_step = float(gradient @ (particular - task.dq_now))
            k_m = self.scale_factor(vector_norm(particular), projected_norm)
            # gamma = dH/dt to first order along the step (section 3): only gamma < 0 can lower H.
            # A NaN (overflowing gradient) compares false and closes the gate as well.
            gamma = along_step + k_m * projected_norm * projected_norm
            if gamma < 0.0:
                lam_used, k_used, dq = p.lambda_, k_m, particular + k_m * projected
            else:
                lam_used, k_used, dq = 0.0, 0.0, particular  # the task is fresh each call: no copy needed
        return Resolution(dq=dq, details=GpmDetails(k_used, lam_used, gamma, h_value, projected_norm, p.factor))


_gpm_line = _native.gpm_line
#: the kernel's codes for GpmParameters.factor
_FACTOR_CODES = {"balanced": 0, "sun": 1, "constant": 2}
