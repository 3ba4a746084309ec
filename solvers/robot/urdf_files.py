"""URDF robot files: the URDF, the arm joints the resolvers move, the joints locked, the base and
mount, per-joint limit overrides and scenario defaults, each checked against the URDF's joint tree.
"""

from __future__ import annotations

from pathlib import Path

from .description import RobotDescription
from .errors import RobotDescriptionError
from .tables import (
    check_keys,
    is_finite_number,
    read_body,
    read_defaults,
    read_limit_values,
    read_mount,
    read_stribeck_velocity,
)
from .urdf import (
    MOVABLE_URDF_JOINTS,
    UrdfTree,
    chain_joints,
    urdf_joint_types,
    urdf_limits,
    urdf_tree,
)

#: Top-level keys of a URDF robot file.
URDF_KEYS = ("name", "description", "stribeck_velocity", "end_effector", "urdf", "joints", "locked", "base", "mount",
             "limits", "defaults")


def _arm_joints(data: dict, tree: UrdfTree, end_effector: str) -> tuple[str, ...]:
    """The robot file's ``joints`` (movable URDF joints, each once), else the chain to the end effector."""
    urdf_name, movable = Path(tree.path).name, tree.movable
    if "joints" not in data:
        joints = chain_joints(tree, end_effector)
        if not joints:
            raise RobotDescriptionError(
                f"no movable joint between the root link {tree.root!r} and end_effector {end_effector!r} of {urdf_name}")
        return joints
    joints = data["joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise RobotDescriptionError("joints must be a non-empty list of URDF joint names")
    for joint in joints:
        if joint not in movable:
            raise RobotDescriptionError(
                f"joints: {joint!r} is not a movable joint of {urdf_name}; movable joints: {', '.join(movable)}")
    if len(set(joints)) != len(joints):
        raise RobotDescriptionError(f"joints: each joint once, got {joints}")
    return tuple(joints)


def _locked_joints(table, tree: UrdfTree, joints: tuple[str, ...]) -> tuple[tuple[str, float], ...]:
    """``locked = { joint = value }``: movable joints outside the arm, at finite values within their limits."""
    if not isinstance(table, dict):
        raise RobotDescriptionError("locked must be a table { joint name = value (rad or m) }")
    locked = []
    for joint, value in table.items():
        if joint not in tree.movable:
            raise RobotDescriptionError(f"locked: {joint!r} is not a movable joint of {Path(tree.path).name}")
        if joint in joints:
            raise RobotDescriptionError(f"locked: {joint!r} is an arm joint (in joints), it cannot be locked")
        if not is_finite_number(value):
            raise RobotDescriptionError(f"locked.{joint} must be a finite number (rad or m), got {value!r}")
        limits = urdf_limits(tree.path, (joint,))
        if not limits.position_lower[0] <= value <= limits.position_upper[0]:
            raise RobotDescriptionError(
                f"locked.{joint} = {value!r} is outside its position limits "
                f"[{limits.position_lower[0]!r}, {limits.position_upper[0]!r}]")
        locked.append((joint, float(value)))
    return tuple(locked)


def _limit_overrides(table, joints: tuple[str, ...]) -> tuple[tuple[str, tuple[tuple[str, float], ...]], ...]:
    """``[limits.<joint>]`` tables of arm joints: the kinds each one replaces."""
    if not isinstance(table, dict):
        raise RobotDescriptionError("limits must hold one table per arm joint: [limits.<joint name>]")
    overrides = []
    for joint, values in table.items():
        if joint not in joints:
            raise RobotDescriptionError(f"limits: {joint!r} is not an arm joint; arm joints: {', '.join(joints)}")
        overrides.append((joint, tuple(read_limit_values(values, f"limits.{joint}").items())))
    return tuple(overrides)


def urdf_robot(data: dict, name: str, description: str) -> RobotDescription:
    """A URDF robot file: the URDF, the arm joints, the locked ones, base, mount, limits, defaults."""
    check_keys(data, URDF_KEYS, "")
    urdf_path = str(data["urdf"])
    end_effector = str(data.get("end_effector", "end_effector"))
    if not Path(urdf_path).is_file():
        raise RobotDescriptionError(f"URDF file of {name!r} not found: {urdf_path}")
    tree = urdf_tree(urdf_path)
    urdf_name = Path(urdf_path).name
    bad = [f"{joint.name} ({joint.type})" for joint in tree.joints.values()
           if joint.type not in MOVABLE_URDF_JOINTS and joint.type != "fixed"]
    if bad:
        raise RobotDescriptionError(f"URDF {urdf_name}: joint types not supported: {', '.join(bad)}")
    joints = _arm_joints(data, tree, end_effector)
    locked = _locked_joints(data.get("locked", {}), tree, joints)
    overrides = _limit_overrides(data.get("limits", {}), joints)
    joint_types = urdf_joint_types(tree, joints)
    robot = RobotDescription(
        name=name,
        description=description,
        stribeck_velocity=read_stribeck_velocity(data, joint_types),
        base=read_body(data["base"], "base") if "base" in data else None,
        urdf_path=urdf_path,
        end_effector=end_effector,
        joints=joints,
        locked=locked,
        limit_overrides=overrides,
        defaults=read_defaults(data.get("defaults"), len(joints)),
        **read_mount(data),
    )
    if "mount" in data and robot.base is None:
        raise RobotDescriptionError("mount needs a [base]: the mount pose places the URDF's root link on the base body")
    robot.limits  # noqa: B018 - checks the limits now (overrides included), not at first use
    return robot
