"""Slack-QP redundancy resolver: floors |theta_dot_i| >= v_s as constraints, not a cost.

    minimise 1/2 |theta_dot - J^+ x_dot|^2 + 1/2 w_c |theta_dot - theta_dot_now|^2 + w_1 sum(s) + 1/2 w_2 |s|^2
    s.t.     J* theta_dot = x_dot,   sigma_i theta_dot_i + s_i >= v_s (1 + margin),   s >= 0,
             lower <= theta_dot <= upper (the joint limits over one control period)

Its parameters and details are :mod:`solvers.parameters.qp`. Modules: :mod:`.signs` (sigma), :mod:`.problem` (scaling,
stages, standard form), :mod:`.pieces` (one module per cost/constraint), :mod:`.backends` (one
module per solver behind :data:`~.backends.BACKENDS`, plus the null-space closed form),
:mod:`.verify` and :mod:`.resolver`. docs/qp.md has the choices and measurements.
"""

from ...parameters.qp import KEEP_SIGNS, SIGN_POLICIES, AdvancedQp, PreviewSettings, QpDetails, QpFallback, QpParameters
from .backends import BACKEND_NAMES, BACKENDS, DEFAULT_CHAIN, UNAVAILABLE, QpSolution, SolverSettings, UnknownBackendError
from .problem import SlackQp, Stage, StandardQp
from .resolver import QpResolver
from .signs import choose_signs

__all__ = [
    "AdvancedQp",
    "BACKENDS",
    "KEEP_SIGNS",
    "PreviewSettings",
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
