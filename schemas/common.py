"""Building blocks shared by the request and response models: bounded finite numbers, vectors, poses.

Every number on the wire is finite: JSON has no NaN or infinity, and bounds keep products such as
``J^+ x_dot`` far from overflow. The bounds are generous physical limits, not tuning values.
"""

from __future__ import annotations

import math
from typing import Annotated, Union

from pydantic import AfterValidator, BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationInfo, field_validator

from . import catalog

#: |q_i| bound, rad (about 160 turns: any wrapped or unwrapped joint angle fits).
JOINT_ANGLE_LIMIT = 1e3
#: |theta_dot_i| bound, rad/s.
JOINT_RATE_LIMIT = 1e3
#: |twist_i| bound, m/s or rad/s.
TWIST_LIMIT = 1e3
#: |position_i| bound, m.
POSITION_LIMIT = 1e6
#: How far from 1 the norm of a quaternion may be; accepted quaternions are normalised.
QUATERNION_NORM_TOLERANCE = 1e-3


def bounded(limit: float, description: str = "") -> type:
    """A finite float in [-limit, limit]."""
    return Annotated[float, Field(ge=-limit, le=limit, allow_inf_nan=False, description=description)]


FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
JointAngle = bounded(JOINT_ANGLE_LIMIT)
JointRate = bounded(JOINT_RATE_LIMIT)

JointAngles = Annotated[list[JointAngle], Field(min_length=1, max_length=catalog.MAX_DOF)]
JointRates = Annotated[list[JointRate], Field(min_length=1, max_length=catalog.MAX_DOF)]
Twist = Annotated[
    list[bounded(TWIST_LIMIT)],
    Field(
        min_length=6,
        max_length=6,
        description="End-effector twist [v_x, v_y, v_z, w_x, w_y, w_z]: linear velocity of the "
        "end-effector origin (m/s) and angular velocity (rad/s), both in the inertial frame.",
    ),
]
Position = Annotated[list[bounded(POSITION_LIMIT)], Field(min_length=3, max_length=3)]
QuaternionXyzw = Annotated[
    list[bounded(1.0 + QUATERNION_NORM_TOLERANCE)], Field(min_length=4, max_length=4)
]
#: Smallest accepted v_s, rad/s (far below any real joint's). The slack QP works in units of v_s;
#: below ~1e-12 rad/s its scaled data reach 1e12 and more, where every backend fails, slowly
#: (found by the fuzzer: 0.1-0.8 s per resolve on the event loop, then the pinv fallback).
STRIBECK_VELOCITY_MIN = 1e-6


def check_stribeck_velocity(value: float) -> float:
    if value < STRIBECK_VELOCITY_MIN:
        raise ValueError(f"must be >= {STRIBECK_VELOCITY_MIN:g} rad/s (got {value:g}): smaller is not physical")
    return value


StribeckVelocity = Annotated[
    float,
    Field(
        gt=0.0,
        le=10.0,
        allow_inf_nan=False,
        json_schema_extra={"minimum": STRIBECK_VELOCITY_MIN},
        description=f"Stribeck velocity v_s (>= {STRIBECK_VELOCITY_MIN:g}), rad/s: joints slower than this crawl. "
        "Default: the robot's own value (paper arm: 0.2 deg/s = 3.4907e-3 rad/s).",
    ),
    AfterValidator(check_stribeck_velocity),
]


#: Tags of a one-value-or-per-joint union (:func:`one_or_per_joint`); pydantic puts the member's tag
#: into an error's location, and :func:`schemas.resolvers.client_errors` drops it again.
ONE_OR_PER_JOINT_TAGS = ("one value", "per joint")


def _one_or_per_joint_tag(value) -> str:
    return ONE_OR_PER_JOINT_TAGS[isinstance(value, list)]


def one_or_per_joint(item) -> type:
    """``item`` or a list of one ``item`` per joint, told apart by the JSON type (array or not), so
    an error is the chosen member's alone (a plain union reports both members' errors)."""
    per_joint = Annotated[list[item], Field(min_length=1, max_length=catalog.MAX_DOF)]
    return Annotated[Union[Annotated[item, Tag(ONE_OR_PER_JOINT_TAGS[0])], Annotated[per_joint, Tag(ONE_OR_PER_JOINT_TAGS[1])]],
                     Discriminator(_one_or_per_joint_tag)]


#: v_s of a run: one value for every joint, or one per joint of the robot (m/s for a prismatic joint).
StribeckVelocities = Annotated[
    one_or_per_joint(StribeckVelocity),
    Field(
        description=f"Stribeck velocity v_s (each >= {STRIBECK_VELOCITY_MIN:g}): one value for every joint, rad/s, or "
        "a list of one per joint of the robot (rad/s for a revolute joint, m/s for a prismatic one); joints slower "
        "than their own v_s crawl. Default: the robot's own value or values (paper arm: 0.2 deg/s = 3.4907e-3 rad/s).",
    ),
]


class WireModel(BaseModel):
    """Strict wire model: unknown fields are errors (a typo must not silently fall back to a default)
    and values are not coerced (``"0.1"`` or ``true`` is not a number, ``"yes"`` is not a boolean;
    JSON integers still count as numbers)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, strict=True)


def check_unit_quaternion(value: list[float] | None) -> list[float] | None:
    if value is None:
        return value
    norm = math.sqrt(sum(v * v for v in value))
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise ValueError(
            f"must be a unit quaternion [x, y, z, w] (norm {norm:.6g}, allowed 1 +/- {QUATERNION_NORM_TOLERANCE:g})"
        )
    return [v / norm for v in value]


def check_robot(value: str) -> str:
    if catalog.robot_dof(value) is None and not catalog.is_open():
        raise ValueError(f"unknown robot {value!r}; available: {', '.join(catalog.robot_names())}")
    return value


def check_joint_vector(value: list[float] | float | None, info: ValidationInfo) -> list[float] | float | None:
    """One entry per joint of the request's ``robot``, or of the validation context's ``robot`` for
    a model without one (a stream's step: the session's robot). Skipped when ``robot`` itself is
    invalid, and for a single number (a field that takes one value for every joint or a list)."""
    if value is None or not isinstance(value, list):
        return value
    # An omitted robot is in info.data with its default; a robot that failed its own validation is
    # absent, and checking q against the default robot would add a spurious length error.
    if "robot" in info.data:
        robot = info.data["robot"]
    elif isinstance(info.context, dict) and "robot" in info.context:
        robot = info.context["robot"]
    else:
        return value
    dof = catalog.robot_dof(robot) if isinstance(robot, str) else None
    if dof is not None and len(value) != dof:
        raise ValueError(f"must have {dof} entries (one per joint of robot {robot!r}), got {len(value)}")
    return value


class BasePose(WireModel):
    """Pose of the free-floating base in the inertial frame."""

    position: Position = Field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        description="Base origin in the inertial frame, m.",
    )
    orientation: QuaternionXyzw = Field(
        default_factory=lambda: [0.0, 0.0, 0.0, 1.0],
        description="Base attitude as a unit quaternion [x, y, z, w] (scalar last), inertial <- base.",
    )

    _unit_orientation = field_validator("orientation")(check_unit_quaternion)


RobotName = Annotated[
    str,
    Field(
        min_length=1,
        max_length=64,
        description="Robot model name (see GET /v1/robots).",
    ),
]
