"""POST /v1/resolve and /v1/resolve/batch: one velocity-level redundancy resolution per state.

Solves ``J* theta_dot = x_dot`` (paper eq. 4) for the joint velocities, with the chosen resolver
deciding how the redundancy is used (eq. 8 for ``gpm``). The request is a discriminated union on
``resolver`` (:func:`schemas.resolvers.choice_union`), built here from the registered resolvers.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, RootModel, create_model, field_validator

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
from .limits import DEFAULT_CONTROL_PERIOD, DEFAULT_POSITION_GAIN, ControlPeriod, LimitOverrides, PositionLimitGain
from .resolvers import choice_union, wire_resolvers

#: Most states one batch request may carry.
MAX_BATCH = 256


class _ChoiceOnly(WireModel):
    """A resolver and, optionally, its parameter block (missing block: the resolver's defaults)."""


#: A resolver choice alone: ``{"resolver": ..., "<resolver>": {...}}``, one variant per resolver.
ResolverChoice = choice_union(_ChoiceOnly, "ResolverChoice")


class ResolveFields(WireModel):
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
    limits: LimitOverrides | None = Field(
        None, description="Tighter joint limits for this request (never looser than the robot's)."
    )
    control_period: ControlPeriod = DEFAULT_CONTROL_PERIOD
    position_limit_gain: PositionLimitGain = DEFAULT_POSITION_GAIN

    _known_robot = field_validator("robot")(check_robot)
    _joint_lengths = field_validator("q", "dq")(check_joint_vector)


#: One resolve request: :class:`ResolveFields` and a resolver choice, one variant per resolver.
ResolveChoice = choice_union(ResolveFields, "ResolveRequest")


class ResolveRequest(RootModel[ResolveChoice]):
    """One state of the free-floating arm, the commanded end-effector twist and the resolver (with
    its optional parameter block), discriminated on ``resolver``. ``.root`` is the variant."""


#: ``diagnostics.<resolver>``: the details block of each registered resolver that has one.
_DetailBlocks = create_model(
    "ResolverDetailBlocks",
    __base__=WireModel,
    **{name: (entry.details | None, None) for name, entry in wire_resolvers().items() if entry.details is not None},
)
#: Names a response may carry in ``resolver``.
ResolverName = Literal[tuple(wire_resolvers())]


class ResolveDiagnostics(_DetailBlocks):
    """Common diagnostics of every resolver, plus the details block of the resolver that ran."""

    task_residual: float = Field(description="||J* theta_dot - x_dot|| (mixed m/s and rad/s, as the twist).")
    sigma_min: float = Field(description="Smallest singular value of J*.")
    damping: float = Field(description="Pseudo-inverse damping used (0 when J* is well conditioned).")
    min_abs_dq: float = Field(description="min_i |theta_dot_i|, rad/s.")
    joints_below_stribeck: list[int] = Field(description="Indices (0-based) of joints with |theta_dot_i| < v_s.")
    solve_time_us: float = Field(description="Resolver wall time, microseconds (J* excluded).")
    notes: list[str] = Field(description="Why the status is not 'ok', when it is not.")
    limited_joints: list[int] = Field(
        description="Indices (0-based) of joints whose command a joint limit changed: scaled into the "
        "limits, or held at a bound by the qp (empty: no limit acted)."
    )
    limit_scale: float = Field(
        description="Uniform factor in [0, 1] applied to theta_dot to bring it within the joint limits "
        "(1: none; the direction is kept and the twist followed this many times as fast)."
    )


class ResolveResponse(WireModel):
    dq: list[float] = Field(description="Joint velocities theta_dot to command, rad/s (all zeros when failed).")
    status: Literal["ok", "degraded", "failed"] = Field(
        description="'ok'; 'degraded' when something was relaxed (damping, slack, a fallback, a joint "
        "limit); 'failed' when no trustworthy or safe answer exists, or q is outside the position "
        "limits (dq is then all zeros, the safe command)."
    )
    resolver: ResolverName = Field(description="Resolver that ran ('pinv' when window_active was false).")
    stribeck_velocity: float | list[float] = Field(
        description="v_s used, rad/s: one value, or one per joint (m/s for a prismatic joint) for a robot with per-joint floors."
    )
    diagnostics: ResolveDiagnostics


class BatchRequest(WireModel):
    requests: list[ResolveChoice] = Field(
        min_length=1, max_length=MAX_BATCH, description=f"States to resolve, at most {MAX_BATCH}."
    )


class BatchResponse(WireModel):
    results: list[ResolveResponse] = Field(description="One result per request, in order.")
