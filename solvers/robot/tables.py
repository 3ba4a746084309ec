"""The tables a robot file of either kind holds: bodies, the mount, v_s, limits, scenario defaults.

Each reader checks its table and names the offending key in its :class:`~.errors.RobotDescriptionError`;
:mod:`.files` (DH robots) and :mod:`.urdf_files` (URDF robots) compose them.
"""

from __future__ import annotations

import math

import numpy as np

from .description import PAPER_STRIBECK_VELOCITY, RigidBody
from .errors import RobotDescriptionError
from .limits import LIMIT_KINDS


def read_vec3(value, what: str) -> tuple[float, float, float]:
    """Three finite numbers (a position, m, or roll-pitch-yaw angles, rad)."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise RobotDescriptionError(f"{what} must be 3 finite numbers")
    return tuple(float(v) for v in arr)


def read_body(table, what: str) -> RigidBody:
    """A body's ``mass`` (kg), ``com`` (m, default the origin) and 3x3 ``inertia`` about the CoM (kg m^2)."""
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with mass, com and inertia")
    if what == "base":
        check_keys(table, ("mass", "com", "inertia"), what)
    try:
        inertia = np.asarray(table["inertia"], dtype=float)
        return RigidBody(
            mass=float(table["mass"]),
            com=read_vec3(table.get("com", [0.0, 0.0, 0.0]), f"{what}.com"),
            inertia=tuple(tuple(float(v) for v in row) for row in np.atleast_2d(inertia)),
        )
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None


def read_stribeck_velocity(data: dict, joint_types: tuple[str, ...]) -> float | tuple[float, ...]:
    """``stribeck_velocity``: one v_s > 0 (rad/s) for every joint, or one per arm joint (rad/s for a
    revolute joint, m/s for a prismatic one). A robot with a prismatic arm joint must give the
    list: a floor in rad/s means nothing for a joint that slides."""
    raw = data.get("stribeck_velocity", PAPER_STRIBECK_VELOCITY)
    per_joint = isinstance(raw, list)
    values = raw if per_joint else [raw]
    if per_joint and len(values) != len(joint_types):
        raise RobotDescriptionError(
            f"stribeck_velocity must have {len(joint_types)} entries (one per arm joint), got {len(values)}")
    parsed = []
    for i, value in enumerate(values):
        what = f"stribeck_velocity[{i}]" if per_joint else "stribeck_velocity"
        unit = "m/s" if per_joint and joint_types[i] == "prismatic" else "rad/s"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RobotDescriptionError(f"{what} must be a number ({unit}), got {value!r}")
        if not (is_finite_number(value) and value > 0.0):
            raise RobotDescriptionError(f"{what} must be positive and finite ({unit}), got {value}")
        parsed.append(float(value))
    if not per_joint and "prismatic" in joint_types:
        raise RobotDescriptionError(
            "stribeck_velocity must be a per-joint list: joint "
            f"{joint_types.index('prismatic')} is prismatic and needs its own floor in m/s")
    if len(set(parsed)) == 1:
        return parsed[0]
    return tuple(parsed)


def is_finite_number(value) -> bool:
    """A TOML int or float that is finite (TOML booleans are not numbers here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_keys(table: dict, allowed, what: str) -> None:
    """A typo in a robot file must not silently change the robot: unknown keys are errors."""
    unknown = [key for key in table if key not in allowed]
    if unknown:
        where = f"{what}: " if what else ""
        raise RobotDescriptionError(f"{where}unknown key {unknown[0]!r}; allowed: {', '.join(allowed)}")


#: Scenario fields a robot file's ``[defaults]`` may set (solvers.simulation.Scenario's names; the
#: run's v_s is the robot's ``stribeck_velocity``).
DEFAULT_KEYS = ("q0", "target_pose", "duration", "control_period", "window", "orientation_convention", "task",
                "clik_gain", "seed", "plant", "physics_step", "friction_scale", "position_limit_gain",
                "goal_position_tolerance", "goal_orientation_tolerance", "friction", "servo")


def read_defaults(table, dof: int) -> tuple[tuple[str, object], ...]:
    """The ``[defaults]`` table: scenario fields, lists made tuples; q0 and target_pose checked
    here for length (the simulator checks every value when a run uses them)."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise RobotDescriptionError("defaults must be a table of scenario fields (q0, target_pose, ...)")
    check_keys(table, DEFAULT_KEYS, "defaults")
    for key, length in (("q0", dof), ("target_pose", 6)):
        if key in table:
            value = table[key]
            if not isinstance(value, list) or len(value) != length or not all(is_finite_number(v) for v in value):
                raise RobotDescriptionError(f"defaults.{key} must be {length} finite numbers")

    def frozen(value):
        if isinstance(value, list):
            return tuple(frozen(v) for v in value)
        if isinstance(value, dict):
            return dict(value)
        return value

    return tuple((key, frozen(value)) for key, value in table.items())


def read_mount(data: dict) -> dict:
    """The ``[mount]`` table (``position`` m, ``rpy`` rad; default identity) as RobotDescription fields."""
    mount = data.get("mount", {})
    if not isinstance(mount, dict):
        raise RobotDescriptionError("mount must be a table with position and rpy")
    check_keys(mount, ("position", "rpy"), "mount")
    return {
        "mount_position": read_vec3(mount.get("position", [0.0, 0.0, 0.0]), "mount.position"),
        "mount_rpy": read_vec3(mount.get("rpy", [0.0, 0.0, 0.0]), "mount.rpy"),
    }


def read_limit_values(table, what: str) -> dict[str, float]:
    """A ``limits`` table of a robot file: the kinds it gives (:data:`LIMIT_KINDS`), as floats.
    Ranges and lower <= upper are checked by :class:`~.limits.JointLimits` once the limits are built."""
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with position_lower, position_upper, velocity, "
                                    "acceleration, torque")
    unknown = sorted(set(table) - set(LIMIT_KINDS))
    if unknown:
        raise RobotDescriptionError(f"{what}: unknown key {unknown[0]!r}; one of {', '.join(LIMIT_KINDS)}")
    values = {}
    for kind in LIMIT_KINDS:
        if kind in table:
            try:
                values[kind] = float(table[kind])
            except (TypeError, ValueError):
                raise RobotDescriptionError(f"{what}.{kind} must be a number") from None
    return values
