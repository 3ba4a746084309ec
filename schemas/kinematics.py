"""POST /v1/kinematics: end-effector pose and the Jacobians of paper eqs. 2-4 at one state."""

from __future__ import annotations

from pydantic import Field, field_validator

from .catalog import DEFAULT_ROBOT
from .common import BasePose, JointAngles, RobotName, WireModel, check_joint_vector, check_robot

Matrix = list[list[float]]


class KinematicsRequest(WireModel):
    robot: RobotName = DEFAULT_ROBOT
    q: JointAngles = Field(description="Joint angles theta, rad, one per joint of the robot.")
    base: BasePose | None = Field(
        None, description="Base pose in the inertial frame; default: origin, identity attitude."
    )

    _known_robot = field_validator("robot")(check_robot)
    _joint_lengths = field_validator("q")(check_joint_vector)


class EndEffectorPose(WireModel):
    position: list[float] = Field(description="End-effector origin in the inertial frame, m.")
    orientation: list[float] = Field(
        description="End-effector attitude, unit quaternion [x, y, z, w], inertial <- end effector."
    )


class KinematicsResponse(WireModel):
    robot: str
    end_effector: EndEffectorPose
    generalized_jacobian: Matrix = Field(
        description="J* (6 x n, eq. 4): rows [v; omega] of the end effector in the inertial frame "
        "per joint rate, with the base moving so that momentum stays zero."
    )
    fixed_base_jacobian: Matrix = Field(
        description="J_m (6 x n, eq. 2): the same rows with the base held still."
    )
    base_jacobian: Matrix = Field(
        description="J_bm (6 x n, eq. 4): base twist [v_b; omega_b] per joint rate, in the BASE frame."
    )
    base_jacobian_frame: str = Field("base", description="Frame of base_jacobian's rows: always 'base'.")
    sigma_min: float = Field(description="Smallest singular value of J*.")
    manipulability: float = Field(description="sqrt(det(J* J*^T)), the product of J*'s singular values.")
