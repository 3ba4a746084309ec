"""GET /v1/robots and /v1/robots/{name}: the robot models the service has loaded."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from .common import WireModel
from .limits import JointLimitsOut


class DHRowOut(WireModel):
    """Modified-DH row (Craig): alpha_{i-1} rad, a_{i-1} m, theta offset rad, d_i m."""

    alpha: float
    a: float
    theta_offset: float
    d: float


class RobotInfo(WireModel):
    name: str
    description: str
    dof: int = Field(description="Number of arm joints n (length of q and dq).")
    source: Literal["dh", "urdf"] = Field(description="How the model is described.")
    joint_names: list[str] = Field(description="The arm joints, in the order of q and dq (a URDF robot's reduced arm).")
    joint_types: list[Literal["revolute", "prismatic"]] = Field(
        description="Per arm joint: 'revolute' (q in rad, dq in rad/s) or 'prismatic' (m, m/s; its limits and floor too)."
    )
    stribeck_velocity: float | list[float] = Field(
        description="Default Stribeck velocity v_s: one value (rad/s), or one per joint (rad/s; m/s for a prismatic joint)."
    )
    end_effector: str = Field(description="Frame whose twist is the task.")
    dh: list[DHRowOut] | None = Field(None, description="DH table (modified convention) when source is 'dh'.")
    urdf: str | None = Field(None, description="URDF file name when source is 'urdf'.")
    limits: JointLimitsOut = Field(description="Joint limits every answer for this robot respects.")


class RobotList(WireModel):
    default: str = Field(description="Robot used when a request names none.")
    robots: list[RobotInfo]
