"""The slack QP's parameters and details (the resolver: :mod:`solvers.resolvers.qp`).

In the scaled joint rates u = theta_dot / v_s (slacks s likewise in units of v_s) it solves

    minimise   1/2 |u - u_ref|^2 + 1/2 w_c |u - u_now|^2 + w_1 sum(s) + 1/2 w_2 |s|^2
    s.t.       J u = x_dot / v_s,   sigma_i u_i + s_i >= 1 + margin,   s >= 0,   lower <= v_s u <= upper

with u_ref = J^+ x_dot / v_s, the signs sigma chosen by ``sign_policy`` and the box the joint
limits over one control period. docs/qp.md says what each parameter changes, with the measurements.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from .fields import ParameterError, check, detail, listed, parameter

#: Every QP backend, in the default fallback order (``qpsolvers`` is there to be chosen, not in
#: that order). Which of them are installed is known only at run time (:mod:`solvers.resolvers.qp.backends`).
Backend = Literal["nullspace", "daqp", "proxsuite", "osqp", "qpsolvers"]
QP_BACKENDS: tuple[str, ...] = get_args(Backend)
#: Sign policies (:mod:`solvers.resolvers.qp.signs`): ``keep`` theta_dot_now's sides, ``interval``
#: the band-free stretch of ker J nearest theta_dot_now, ``preview`` a plan over the next seconds,
#: ``plan`` a plan of the whole manoeuvre (:mod:`solvers.planning`).
SignPolicy = Literal["keep", "interval", "preview", "plan"]
SIGN_POLICIES: tuple[str, ...] = get_args(SignPolicy)
#: Most predicted tasks per preview plan (horizon / step): the plan's cost grows with it.
MAX_PREVIEW_STEPS = 100
#: Largest slack weight accepted: at 1e12 the scaled QP is so ill-conditioned that no backend's
#: answer passes verification at some states; up to 1e9 every backend answers.
QP_WEIGHT_LIMIT = 1e9


@dataclass(frozen=True)
class PreviewSettings:
    """The ``preview`` policy's look-ahead (:mod:`solvers.resolvers.qp.preview`)."""

    horizon: float = parameter(1.0, "How far ahead the plan looks, s (at most 100 steps, at least one).", gt=0.0,
                               le=100.0)
    step: float = parameter(0.1, "Time between predicted tasks and between two plans, s (>= 0.01 s: at most 100 "
                            "plans per simulated second).", ge=0.01, le=10.0)

    def __post_init__(self) -> None:
        check(self)
        if self.horizon < self.step:
            raise ParameterError("horizon", f"must be >= step ({self.step!r} s), got {self.horizon!r}")
        if self.horizon > MAX_PREVIEW_STEPS * self.step * (1 + 1e-12):
            raise ParameterError("horizon", f"must be at most {MAX_PREVIEW_STEPS} steps "
                                 f"({MAX_PREVIEW_STEPS * self.step:g} s), got {self.horizon!r}")


@dataclass(frozen=True)
class AdvancedQp:
    """Weights and accuracy that do not change an exact answer (they matter only when floors take
    slack or the task is relaxed); tests and benchmarks vary them, users need not."""

    slack_linear_weight: float = parameter(1e3, "w_1 > 0 per unit of floor slack (slack in units of v_s). "
                                           "Exactness does not depend on it: floors are hard in a first stage.",
                                           gt=0.0, le=QP_WEIGHT_LIMIT)
    slack_quadratic_weight: float = parameter(1.0, "w_2 > 0 on |s|^2 (keeps the Hessian positive definite).",
                                              gt=0.0, le=QP_WEIGHT_LIMIT)
    task_slack_weight: float = parameter(1e4, "w_t > 0 on |J u - x_dot / v_s|^2 when the task equality has to be "
                                         "relaxed (near-singular J*); equivalent damping sqrt((1 + w_c) / w_t).",
                                         gt=0.0, le=QP_WEIGHT_LIMIT)
    tolerance: float = parameter(1e-9, "Solver accuracy in units of v_s (>= 1e-12: tighter only makes first-order "
                                 "solvers iterate to their limit).", ge=1e-12, le=1e-2)

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class QpParameters:
    """Parameters of the slack QP (module docstring); raises :class:`~.fields.ParameterError`
    naming a bad field. Whether the named backends are installed is checked when the resolver
    is built (:class:`solvers.resolvers.qp.QpResolver`)."""

    backend: Backend = parameter("nullspace", "Backend that answers first; the others follow as fallbacks. "
                                 "'nullspace': closed forms after eliminating the task equality through ker J*; "
                                 "'qpsolvers' calls the solver named by 'solver'.")
    fallbacks: tuple[Backend, ...] | None = parameter(
        None, "Backends tried after 'backend' fails, in order; null: every other installed backend but "
        "'qpsolvers'. The chain ends at pinv.", max_length=len(QP_BACKENDS))
    solver: str | None = parameter(None, "Solver of the 'qpsolvers' backend: any of qpsolvers' installed solvers "
                                   "(daqp, osqp, proxqp, ...); null: daqp, else proxqp, else osqp. Only with "
                                   "'qpsolvers' as backend or fallback.", max_length=64)
    margin: float = parameter(0.5, "Floors sit at v_s (1 + margin); dimensionless, >= 0.", ge=0.0, le=10.0)
    continuity_weight: float = parameter(1.0, "w_c >= 0: weight of |theta_dot - theta_dot_now|^2 relative to "
                                         "|theta_dot - J*^+ x_dot|^2.", ge=0.0, le=QP_WEIGHT_LIMIT)
    sign_policy: SignPolicy = parameter(
        "interval", "Which side of the non-convex floor each joint takes: 'keep' theta_dot_now's; 'interval' the "
        "band-free stretch of ker J* nearest theta_dot_now; 'preview' the null-space motion planned over the "
        "next preview.horizon seconds from the sequence's history (a simulation or a /v1/stream session; "
        "one /v1/resolve call has none and answers as 'interval'); 'plan' the null-space motion of a plan of the "
        "whole manoeuvre (simulate, compare and sweeps plan first; a /v1/stream session opened with a plan "
        "follows it; /v1/resolve answers as 'interval'; needs max_acceleration).")
    max_acceleration: float | None = parameter(
        0.05, "The null-space motion changes each joint by at most this times the control period per step, "
        "rad/s^2, where the task and the joint limits allow (every sign policy and backend, on a one-dimensional "
        "kernel); null for no bound ('plan' needs one).", gt=0.0,
        le=1e6)
    preview: PreviewSettings = parameter(PreviewSettings, "sign_policy 'preview': the look-ahead.")
    task_tolerance: float | None = parameter(
        None, "'interval' and 'preview': where no theta_dot meets the task exactly with every joint clear of the "
        "band within the step's reach, answer one with every joint clear and ||J* theta_dot - x_dot|| at most "
        "this (the twist's mixed m/s and rad/s, inertial frame), status 'degraded'; null (default): never relax "
        "the task.", gt=0.0, le=1.0)
    advanced: AdvancedQp = parameter(AdvancedQp, "Slack weights and solver accuracy (they do not change an exact "
                                     "answer).")
    time_limit_s: float | None = parameter(
        None, "An answer slower than this is rejected and the next backend tried, s; null: none. The service "
        "sets it on its routes (STRIBECK_RESOLVE_QP_TIME_LIMIT_SECONDS); simulations run without one, so they "
        "stay deterministic.", gt=0.0, le=1.0, wire=False)

    def __post_init__(self) -> None:
        check(self)
        if self.solver is not None and "qpsolvers" not in (self.backend, *(self.fallbacks or ())):
            raise ParameterError("solver", "only the 'qpsolvers' backend calls a named solver; set backend (or a "
                                 "fallback) to 'qpsolvers'", "QpParameters")
        if self.sign_policy == "plan":
            _check_plan_policy(self.max_acceleration, self.task_tolerance)

    @classmethod
    def keep_signs(cls, **changes) -> QpParameters:
        """The slack QP with the ``keep`` sign policy, floors at 1.01 v_s and no slew bound
        (:data:`KEEP_SIGNS`), with ``changes`` (any fields) on top."""
        return cls(**{**KEEP_SIGNS, **changes})


def _check_plan_policy(max_acceleration, task_tolerance) -> None:
    """``plan`` bounds every step's change of the command by max_acceleration x period and its
    commands meet the task exactly: it needs the one and cannot take the other."""
    if max_acceleration is None:
        raise ParameterError("sign_policy", "'plan' needs a max_acceleration (the plan's bound on every joint's "
                             "rate change); max_acceleration is null", "QpParameters")
    if task_tolerance is not None:
        raise ParameterError("task_tolerance", "sign_policy 'plan' follows a plan that meets the task exactly; "
                             "leave task_tolerance null", "QpParameters")


#: The fields that make :class:`QpParameters` the keep-signs slack QP (sitting on the floor at
#: 1.01 v_s, keep's signs, no slew bound), as on the wire's ``qp`` block.
KEEP_SIGNS = {"sign_policy": "keep", "margin": 0.01, "max_acceleration": None}


@dataclass(slots=True)
class QpFallback:
    """A backend whose answer was rejected, and why."""

    backend: str = detail("Backend whose answer was rejected.")
    reason: str = detail("Why (solver status, failed verification, time limit, ...).")


@dataclass(slots=True)
class QpDetails:
    """What the slack QP did: the one record of every answer path (docs/qp.md reads it)."""

    backend: str = detail("Backend that produced the answer (after any fallback); 'pinv' when every backend failed.")
    solver_status: str = detail("The backend's own status ('closed_form', 'interval', 'preview', 'plan' "
                                "for the null-space lanes).")
    iterations: int = detail("Backend iterations (0 for the closed forms).")
    stage: str = detail("Which problem answered: 'hard' floors, floors with 'slack', task 'relaxed', or 'pinv'.")
    slack: list[float] = detail("Floor slack per joint, rad/s (0: floor met).")
    signs: list[int] = detail("Direction chosen per joint for the floor: -1 or +1.")
    objective: float = detail("Objective value at the solution (scaled units).")
    floor: float = detail("Floor |theta_dot_i| >= v_s (1 + margin) in force, rad/s.")
    fallbacks: list[QpFallback] = listed("Backends tried and rejected before the answer, in order.")
    verified: bool = detail("The returned theta_dot was checked against the constraints.", default=True)
    task_slack_norm: float = detail("||J* theta_dot - x_dot|| allowed by a relaxed task (0: exact).", default=0.0)
