"""Slack-QP redundancy resolver: floors |theta_dot_i| >= v_s as constraints, not a cost.

    minimise 1/2 |theta_dot - J^+ x_dot|^2 + 1/2 w_c |theta_dot - theta_dot_now|^2 + w_1 sum(s) + 1/2 w_2 |s|^2
    s.t.     J* theta_dot = x_dot,   sigma_i theta_dot_i + s_i >= v_s (1 + margin),   s >= 0,
             |theta_dot_i| <= dq_max (when given)

Modules: :mod:`.parameters` (QpParameters), :mod:`.signs` (sigma), :mod:`.problem` (scaling,
stages, standard form), :mod:`.pieces` (one module per cost/constraint), :mod:`.backends` (one
module per solver behind :data:`~.backends.BACKENDS`, plus the null-space closed form),
:mod:`.verify` and :mod:`.resolver`. docs/qp.md has the choices and measurements.
"""

from .backends import BACKEND_NAMES, BACKENDS, DEFAULT_CHAIN, UNAVAILABLE, QpSolution, SolverSettings
from .details import QpDetails, QpFallback
from .parameters import QpParameters, UnknownBackendError
from .problem import SlackQp, Stage, StandardQp
from .resolver import QpResolver
from .signs import SIGN_POLICIES, choose_signs

__all__ = [
    "BACKENDS",
    "BACKEND_NAMES",
    "DEFAULT_CHAIN",
    "QpDetails",
    "QpFallback",
    "SIGN_POLICIES",
    "QpParameters",
    "QpResolver",
    "QpSolution",
    "SlackQp",
    "SolverSettings",
    "Stage",
    "StandardQp",
    "UNAVAILABLE",
    "UnknownBackendError",
    "choose_signs",
]
