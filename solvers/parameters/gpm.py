"""The gradient projection method's parameters and details (paper eqs. 8-11).

    theta_dot = J^+ x_dot + k_m (I - J^+ J) grad H,   H = sum_i 1 / (theta_dot_i^2 - v_s^2)^2,
    k_m = lambda ||J^+ x_dot|| / (||J^+ x_dot + (I - J^+ J) grad H|| + rho)

(the resolver: :mod:`solvers.resolvers.gpm`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from .fields import check, detail, parameter

Factor = Literal["balanced", "sun", "constant"]
FACTORS: tuple[str, ...] = get_args(Factor)


@dataclass(frozen=True)
class GpmParameters:
    """Parameters of eqs. 8-11 (raises :class:`~.fields.ParameterError` naming a bad field)."""

    lambda_: float = parameter(
        -1.0, "Amplification factor lambda of eq. 11 (signed: negative descends H of eq. 9). Dimensionless for "
        "factor 'balanced' and 'sun'; for 'constant' it is k itself, in rad/s per unit of grad H ((rad/s)^-5), "
        "so it must be tiny.", ge=-1e3, le=1e3, alias="lambda")
    rho: float = parameter(1e-4, "Constant rational factor rho of eq. 11 (> 0, keeps k_m finite), rad/s. Paper: 1e-4.",
                           gt=0.0, le=1e3)
    factor: Factor = parameter("balanced", "Proportional factor: 'balanced' (eq. 11, the paper), 'sun' (Sun's k_c, "
                               "eq. 1) or 'constant' (k = lambda).")
    pole_guard: float = parameter(1e-6, "Relative guard on |theta_dot_i^2 - v_s^2| near the pole of eq. 9: the gap "
                                  "is held at least pole_guard v_s^2 (dimensionless, in (0, 1)).", gt=0.0, lt=1.0)

    def __post_init__(self) -> None:
        check(self)


@dataclass(slots=True)
class GpmDetails:
    """What the gradient projection did (eqs. 8-11), in ``Resolution.details``."""

    k_m: float = detail("Proportional factor used (0 when gated off by gamma).")
    lambda_: float = detail("Amplification factor used (0 when gamma >= 0).", alias="lambda")
    gamma: float = detail("Motion optimisation parameter: first-order change of H along the step.")
    H: float = detail("Performance index of eq. 9 at theta_dot_now, (rad/s)^-4.")
    null_space_gradient_norm: float = detail("||(I - J^+ J) grad H||.")
    factor: str = detail("Proportional factor kind: balanced | sun | constant.")
