"""POST /v1/resolve and /v1/resolve/batch: one velocity-level redundancy resolution per state.

Solves ``J* theta_dot = x_dot`` (paper eq. 4) for the joint velocities, with the chosen resolver
deciding how the redundancy is used (eq. 8 for ``gpm``). The request is a discriminated union on
``resolver`` (:func:`schemas.resolvers.choice_union`), built here from the registered resolvers.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, RootModel, ValidationInfo, create_model, field_validator

from solvers.parameters.notes import NOTE_CODES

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


class StepSessionFields(WireModel):
    """What stays fixed over a sequence of commands: the robot, v_s, the joint limits and the
    control period (a resolve request carries them; a stream's opening frame sets them once)."""

    robot: RobotName = DEFAULT_ROBOT
    stribeck_velocity: StribeckVelocity | None = None
    limits: LimitOverrides | None = Field(
        None, description="Tighter joint limits (never looser than the robot's)."
    )
    control_period: ControlPeriod = DEFAULT_CONTROL_PERIOD
    position_limit_gain: PositionLimitGain = DEFAULT_POSITION_GAIN

    _known_robot = field_validator("robot")(check_robot)


class StepStateFields(WireModel):
    """One state of the free-floating arm, the commanded end-effector twist and the window weight.

    The joint vectors have one entry per joint of the robot: the request's ``robot``, or the
    session's (given as the validation context ``{"robot": name}``).
    """

    q: JointAngles = Field(description="Joint angles theta, rad, one per joint of the robot.")
    dq: JointRates = Field(
        description="Current joint velocities theta_dot_now, rad/s, one per joint: the measured rates (the "
        "previous command when the arm follows its commands exactly). gpm's grad H and the qp's continuity "
        "term and bounded change start from them."
    )
    base: BasePose | None = Field(
        None, description="Base pose in the inertial frame; default: origin, identity attitude."
    )
    twist: Twist
    window_active: bool = Field(
        True,
        description="False runs plain pinv whatever the resolver, as the paper does outside its "
        "optimisation window [t1, t2] (the same as window_weight 0).",
    )
    window_weight: float = Field(
        1.0,
        ge=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="Weight w of the resolver's answer in the command w theta_dot_opt + (1 - w) J*^+ x_dot: "
        "1 inside the optimisation window, 0 outside it (plain pinv), in between on the window's ramps. "
        "The simulator's series give the weight of each of its steps (series.window_weight).",
    )

    _joint_lengths = field_validator("q", "dq")(check_joint_vector)

    @field_validator("window_weight")
    @classmethod
    def _agrees_with_window_active(cls, weight: float, info: ValidationInfo) -> float:
        if weight > 0.0 and info.data.get("window_active") is False:
            raise ValueError("must be 0 (or left out) when window_active is false")
        return weight


class ResolveFields(StepStateFields, StepSessionFields):
    """One state of the free-floating arm, the commanded end-effector twist and the settings of
    the step (:class:`StepSessionFields` first, then :class:`StepStateFields`)."""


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


class ResolveNote(WireModel):
    """One note of an answer."""

    code: Literal[tuple(NOTE_CODES)] = Field(description="What happened (stable; docs/api.md lists them): "
                                             + "; ".join(f"'{code}': {meaning}" for code, meaning in NOTE_CODES.items()))
    joints: list[int] = Field(description="0-based joints the note is about (empty: the whole answer).")
    message: str = Field(description="The same in words, with the numbers.")


class ResolveDiagnostics(_DetailBlocks):
    """Common diagnostics of every resolver, plus the details block of the resolver that ran."""

    task_residual: float = Field(description="||J* theta_dot - x_dot|| (mixed m/s and rad/s, as the twist).")
    sigma_min: float = Field(description="Smallest singular value of J*.")
    damping: float = Field(description="Pseudo-inverse damping used (0 when J* is well conditioned).")
    min_abs_dq: float = Field(description="min_i |theta_dot_i|, rad/s.")
    joints_below_stribeck: list[int] = Field(description="Indices (0-based) of joints with |theta_dot_i| < v_s.")
    solve_time_us: float = Field(description="Resolver wall time, microseconds (J* excluded).")
    notes: list[ResolveNote] = Field(description="Why the status is not 'ok', when it is not: a code to branch on, "
                                     "the joints it is about and the same in words.")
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
