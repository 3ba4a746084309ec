"""Parameters of the slack QP resolver, validated at construction.

Weights are dimensionless because the QP is solved in *scaled* variables (see
:mod:`.problem`): joint velocities and slacks in units of the Stribeck velocity v_s, so the floor
reads ``sigma_i u_i + s_i >= 1 + margin`` and solver tolerances of 1e-9 mean 1e-9 v_s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..registry import ParameterError
from .signs import SIGN_POLICIES


class UnknownBackendError(ParameterError):
    """``QpParameters.backend`` (or a fallback, or the qpsolvers ``solver``) names nothing installed."""


#: Smallest ``dq_max``, rad/s: far below any Stribeck velocity (~1e-3 rad/s), and far above the
#: subnormal numbers at which dq_max / v_s underflows to 0 in the scaled problem (measured: at
#: dq_max = 5e-324 every backend failed and one step took 40 ms instead of 1.4 ms).
MIN_DQ_MAX = 1e-9
#: Most predicted tasks per plan (preview_horizon / preview_step): the plan's cost grows with it
#: and its margin weight (:data:`.preview.MARGIN_WEIGHT`) stays below one joint-sample up to it.
MAX_PREVIEW_STEPS = 100
#: Shortest preview_step, s: at most 100 plans per simulated second, each of at most
#: MAX_PREVIEW_STEPS x MAX_GRID_CELLS stage costs, so a run's planning stays bounded.
MIN_PREVIEW_STEP = 0.01


def _check_positive(name: str, value: float, *, allow_zero: bool = False) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(name, f"must be a finite number {bound}, got {value!r}", "QpParameters")


def _check_backend(field: str, name: str) -> None:
    # Read here, not at import: the backends import the problem, which imports this module.
    from .backends import BACKEND_NAMES, BACKENDS, UNAVAILABLE

    if name not in BACKEND_NAMES:
        raise UnknownBackendError(field, f"unknown backend {name!r}; choose one of {', '.join(BACKEND_NAMES)}",
                                  "QpParameters")
    if name in UNAVAILABLE:
        raise UnknownBackendError(field, f"backend {name!r} is {UNAVAILABLE[name]}; installed: {', '.join(BACKENDS)}",
                                  "QpParameters")


def _check_solver(solver: str, chain: tuple[str, ...]) -> None:
    if "qpsolvers" not in chain:
        raise ParameterError("solver", "only the 'qpsolvers' backend calls a named solver; set backend (or a "
                             "fallback) to 'qpsolvers'", "QpParameters")
    from .backends.qpsolvers_ import available_solvers

    installed = available_solvers()
    if solver not in installed:
        raise UnknownBackendError("solver", f"qpsolvers has no solver {solver!r} installed; installed: "
                                  f"{', '.join(installed) or 'none'}", "QpParameters")


@dataclass(frozen=True)
class QpParameters:
    """Slack QP: minimise

        1/2 |u - u_ref|^2 + 1/2 w_c |u - u_now|^2 + w_1 sum(s) + 1/2 w_2 |s|^2
        s.t.  J u = x_dot / v_s,   sigma_i u_i + s_i >= 1 + margin,   s >= 0,   |u_i| <= dq_max / v_s

    with u = theta_dot / v_s (and s likewise in units of v_s).

    Attributes:
        backend: solver that answers first: ``nullspace`` (closed form / tiny QP after eliminating
            the equality through ker J), ``daqp``, ``proxsuite``, ``osqp``, or ``qpsolvers`` (any
            solver that package has installed, named by ``solver``).
        continuity_weight: w_c >= 0, weight of |theta_dot - theta_dot_now|^2 relative to the
            tracking term |theta_dot - J^+ x_dot|^2 (dimensionless).
        slack_linear_weight: w_1 > 0, per unit of slack (in v_s). Exactness does not depend on it:
            floors are hard in a first stage, slack only enters when that stage is infeasible.
        slack_quadratic_weight: w_2 > 0 (keeps the Hessian positive definite for every backend).
        margin: floors sit at v_s (1 + margin), margin >= 0 (default 1 %).
        sign_policy: which side of the non-convex floor each joint takes (:mod:`.signs`;
            ``interval`` chooses among every band-free interval, :mod:`.intervals`).
        hysteresis: ``interval`` policy: how much farther (rad/s along ker J) the interval of
            theta_dot_now's own signs may be than the nearest one and still be kept.
        max_acceleration: ``interval`` policy: the null-space motion changes by at most
            max_acceleration x period per call (rad/s^2), when the caller gives the period
            (the simulator does); None for no bound. Moving between intervals is then a slew,
            not a step.
        preview_horizon: ``preview`` policy: how far ahead the plan looks, s (tasks predicted
            every ``preview_step`` up to this time ahead, :mod:`.preview`).
        preview_step: ``preview`` policy: the time between predicted tasks and between two plans, s.
        window_blend: the simulator ramps this resolver in over the window_blend seconds before
            t1 and out over those after t2 (s; 0 switches at t1 and t2, as the paper does).
            A one-step caller (REST) does its own windowing.
        task_tolerance: ``interval`` / ``preview`` policies: where no band-free theta_dot meets the
            task exactly within the call's reach, a theta_dot with every joint clear and a task
            error ||J theta_dot - x_dot|| of at most this (the twist's mixed m/s and rad/s) is
            answered instead, ``degraded`` (:mod:`.relaxation`); None (default): never.
        dq_max: joint speed limit |theta_dot_i| <= dq_max, rad/s, or None.
        task_slack_weight: w_t > 0, weight of |J u - x_dot / v_s|^2 when the equality is relaxed
            (singular J*, or the speed limit makes it infeasible). Equivalent damping
            sqrt((1 + w_c) / w_t).
        fallbacks: backends tried, in order, after ``backend`` fails; None means every other
            installed backend in the default order (``qpsolvers`` only when named). The chain
            always ends at pinv.
        tolerance: solver accuracy in scaled units (1e-9 v_s by default).
        time_limit_s: an answer that took longer than this is rejected (and the next backend is
            tried); None for no limit. OSQP also gets it as its own time limit.
        solver: the solver of the ``qpsolvers`` backend, one of ``qpsolvers.available_solvers``
            (None: daqp, else proxqp, else osqp, else the first installed). Set it only with
            ``qpsolvers`` in the chain.
    """

    backend: str = "nullspace"
    continuity_weight: float = 1.0
    slack_linear_weight: float = 1e3
    slack_quadratic_weight: float = 1.0
    margin: float = 0.5
    sign_policy: str = "interval"
    hysteresis: float = 0.0
    max_acceleration: float | None = 0.05
    preview_horizon: float = 1.0
    preview_step: float = 0.1
    window_blend: float = 2.0
    task_tolerance: float | None = None
    dq_max: float | None = None
    task_slack_weight: float = 1e4
    fallbacks: tuple[str, ...] | None = None
    tolerance: float = 1e-9
    time_limit_s: float | None = None
    solver: str | None = None

    def __post_init__(self):
        _check_backend("backend", self.backend)
        if self.fallbacks is not None:
            object.__setattr__(self, "fallbacks", tuple(self.fallbacks))
            for name in self.fallbacks:
                _check_backend("fallbacks", name)
        if self.solver is not None:
            _check_solver(self.solver, self.chain)
        if self.sign_policy not in SIGN_POLICIES:
            raise ParameterError("sign_policy", f"unknown policy {self.sign_policy!r}; choose one of "
                                 f"{', '.join(SIGN_POLICIES)}", "QpParameters")
        _check_positive("continuity_weight", self.continuity_weight, allow_zero=True)
        _check_positive("slack_linear_weight", self.slack_linear_weight)
        _check_positive("slack_quadratic_weight", self.slack_quadratic_weight)
        _check_positive("margin", self.margin, allow_zero=True)
        _check_positive("task_slack_weight", self.task_slack_weight)
        _check_positive("tolerance", self.tolerance)
        _check_positive("hysteresis", self.hysteresis, allow_zero=True)
        _check_positive("window_blend", self.window_blend, allow_zero=True)
        _check_positive("preview_step", self.preview_step)
        if self.preview_step < MIN_PREVIEW_STEP:
            raise ParameterError("preview_step", f"must be >= {MIN_PREVIEW_STEP:g} s, got {self.preview_step!r}",
                                 "QpParameters")
        _check_positive("preview_horizon", self.preview_horizon)
        if self.preview_horizon < self.preview_step:
            raise ParameterError("preview_horizon", f"must be >= preview_step ({self.preview_step!r} s), got "
                                 f"{self.preview_horizon!r}", "QpParameters")
        if self.preview_horizon > MAX_PREVIEW_STEPS * self.preview_step:
            raise ParameterError("preview_horizon", f"must be at most {MAX_PREVIEW_STEPS} preview steps "
                                 f"({MAX_PREVIEW_STEPS * self.preview_step:g} s), got {self.preview_horizon!r}",
                                 "QpParameters")
        if self.max_acceleration is not None:
            _check_positive("max_acceleration", self.max_acceleration)
        if self.task_tolerance is not None:
            _check_positive("task_tolerance", self.task_tolerance)
        if self.dq_max is not None:
            _check_positive("dq_max", self.dq_max)
            if self.dq_max < MIN_DQ_MAX:
                raise ParameterError("dq_max", f"must be >= {MIN_DQ_MAX:g} rad/s, got {self.dq_max!r}", "QpParameters")
        if self.time_limit_s is not None:
            _check_positive("time_limit_s", self.time_limit_s)
        # Plain floats: a numpy scalar (a valid float subclass) would make every float operation
        # of the closed form a numpy one, ~5x slower, and leak numpy types into the details.
        for name in _FLOAT_FIELDS:
            value = getattr(self, name)
            if value is not None and type(value) is not float:
                object.__setattr__(self, name, float(value))

    @classmethod
    def keep_signs(cls, **changes) -> QpParameters:
        """The slack QP with the ``keep`` sign policy, floors at 1.01 v_s, no slew bound and the
        optimisation switched on at t1 and off at t2 (:data:`KEEP_SIGNS`), with ``changes``
        (any fields) on top."""
        return cls(**{**KEEP_SIGNS, **changes})

    @property
    def chain(self) -> tuple[str, ...]:
        """Backends in the order they are tried."""
        from .backends import DEFAULT_CHAIN

        rest = self.fallbacks if self.fallbacks is not None else DEFAULT_CHAIN
        return (self.backend,) + tuple(name for name in rest if name != self.backend)


#: The fields that make :class:`QpParameters` the keep-signs slack QP (sitting on the floor at
#: 1.01 v_s, keep's signs, no slew bound, a switch at t1 and t2), as on the wire's ``qp`` block.
KEEP_SIGNS = {"sign_policy": "keep", "margin": 0.01, "max_acceleration": None, "window_blend": 0.0}

_FLOAT_FIELDS = ("continuity_weight", "slack_linear_weight", "slack_quadratic_weight", "margin", "hysteresis",
                 "max_acceleration", "preview_horizon", "preview_step", "window_blend", "task_tolerance", "dq_max",
                 "task_slack_weight", "tolerance", "time_limit_s")
