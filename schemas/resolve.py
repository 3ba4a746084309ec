"""POST /v1/resolve and /v1/resolve/batch: one velocity-level redundancy resolution per state.

Solves ``J* theta_dot = x_dot`` (paper eq. 4) for the joint velocities, with the chosen resolver
deciding how the redundancy is used (eq. 8 for ``gpm``).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from .catalog import DEFAULT_ROBOT
from .common import (
    BasePose,
    JointAngles,
    JointRates,
    RobotName,
    StribeckVelocity,
    Twist,
    WireModel,
    check_joint_vector,
    check_robot,
)
from .resolvers import ResolverChoice, ResolverName

#: Most states one batch request may carry.
MAX_BATCH = 256


class ResolveRequest(ResolverChoice):
    """One state of the free-floating arm and the commanded end-effector twist."""

    robot: RobotName = DEFAULT_ROBOT
    q: JointAngles = Field(description="Joint angles theta, rad, one per joint of the robot.")
    dq: JointRates = Field(
        description="Current joint velocities theta_dot_now, rad/s, one per joint (used by gpm's "
        "grad H and by qp's continuity term)."
    )
    base: BasePose | None = Field(
        None, description="Base pose in the inertial frame; default: origin, identity attitude."
    )
    twist: Twist
    stribeck_velocity: StribeckVelocity | None = None
    window_active: bool = Field(
        True,
        description="False runs plain pinv whatever the resolver, as the paper does outside its "
        "optimisation window [t1, t2].",
    )

    _known_robot = field_validator("robot")(check_robot)
    _joint_lengths = field_validator("q", "dq")(check_joint_vector)


class GpmDetails(WireModel):
    """What the gradient projection did (eqs. 8-11). Values are null only if not finite."""

    k_m: float | None = Field(description="Proportional factor used (0 when gated off by gamma).")
    lambda_: float | None = Field(alias="lambda", description="Amplification factor used (0 when gamma >= 0).")
    gamma: float | None = Field(description="Motion optimisation parameter: first-order change of H along the step.")
    H: float | None = Field(description="Performance index of eq. 9 at theta_dot_now, (rad/s)^-4.")
    null_space_gradient_norm: float | None = Field(description="||(I - J^+ J) grad H||.")
    factor: str = Field(description="Proportional factor kind: balanced | sun | constant.")


class QpFallback(WireModel):
    backend: str = Field(description="Backend whose answer was rejected.")
    reason: str = Field(description="Why (solver status, failed verification, time limit, ...).")


class QpDetails(WireModel):
    """What the slack QP did."""

    backend: str = Field(description="Backend that produced the answer (after any fallback).")
    solver_status: str = Field(description="The backend's own status string.")
    iterations: int | None = Field(None, description="Backend iterations, when it reports them.")
    slack: list[float | None] = Field(description="Floor slack per joint, rad/s (0: floor met).")
    signs: list[int] = Field(description="Direction chosen per joint for the floor: -1 or +1.")
    objective: float | None = Field(None, description="Objective value at the solution.")
    stage: str = Field("", description="Which problem answered: hard floors, floors with slack, or task relaxed.")
    floor: float | None = Field(None, description="Floor |theta_dot_i| >= v_s (1 + margin) in force, rad/s.")
    task_slack_norm: float | None = Field(None, description="||J* theta_dot - x_dot|| allowed by a relaxed task (0: exact).")
    fallbacks: list[QpFallback] = Field(default_factory=list, description="Backends tried and rejected before the answer, in order.")
    verified: bool | None = Field(None, description="The returned theta_dot was checked against the constraints.")


class ResolveDiagnostics(WireModel):
    """Common diagnostics of every resolver, plus the block of the resolver that ran."""

    task_residual: float = Field(description="||J* theta_dot - x_dot|| (mixed m/s and rad/s, as the twist).")
    sigma_min: float = Field(description="Smallest singular value of J*.")
    damping: float = Field(description="Pseudo-inverse damping used (0 when J* is well conditioned).")
    min_abs_dq: float = Field(description="min_i |theta_dot_i|, rad/s.")
    joints_below_stribeck: list[int] = Field(description="Indices (0-based) of joints with |theta_dot_i| < v_s.")
    solve_time_us: float = Field(description="Resolver wall time, microseconds (J* excluded).")
    notes: list[str] = Field(description="Why the status is not 'ok', when it is not.")
    gpm: GpmDetails | None = None
    qp: QpDetails | None = None


class ResolveResponse(WireModel):
    dq: list[float] = Field(description="Joint velocities theta_dot to command, rad/s (all zeros when failed).")
    status: Literal["ok", "degraded", "failed"] = Field(
        description="'ok'; 'degraded' when something was relaxed (damping, slack, a fallback); "
        "'failed' when no trustworthy answer exists (dq is then all zeros, the safe command)."
    )
    resolver: ResolverName = Field(description="Resolver that ran ('pinv' when window_active was false).")
    stribeck_velocity: float = Field(description="v_s used, rad/s.")
    diagnostics: ResolveDiagnostics


class BatchRequest(WireModel):
    requests: list[ResolveRequest] = Field(
        min_length=1, max_length=MAX_BATCH, description=f"States to resolve, at most {MAX_BATCH}."
    )


class BatchResponse(WireModel):
    results: list[ResolveResponse] = Field(description="One result per request, in order.")
