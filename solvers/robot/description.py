"""The description dataclasses: a free-floating manipulator as constant, serialisable data.

A :class:`RobotDescription` is a base body, a mount pose and a chain of modified-DH links
(:class:`DHLink`: a :class:`DHRow` and the :class:`RigidBody` it moves), or a pointer to a URDF
with the robot file's joint choices; :mod:`solvers.model` turns it into a Pinocchio model once.
The DH convention is in :mod:`solvers.robot`'s docstring and :mod:`.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import RobotDescriptionError
from .limits import JointLimits
from .urdf import chain_joints, urdf_joint_types, urdf_limits, urdf_tree

#: Paper section 4.2: |theta_dot_limit| = 0.2 deg/s.
PAPER_STRIBECK_VELOCITY = float(np.deg2rad(0.2))


@dataclass(frozen=True)
class DHRow:
    """One modified-DH row: ``(alpha_{i-1}, a_{i-1}, theta_offset_i, d_i)`` in rad and m."""

    alpha: float
    a: float
    theta_offset: float
    d: float


@dataclass(frozen=True)
class RigidBody:
    """Mass (kg), CoM (m) and 3x3 inertia about the CoM (kg m^2) in the body's own frame."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        inertia = np.asarray(self.inertia, dtype=float)
        if not self.mass > 0 or not np.isfinite(self.mass):
            raise RobotDescriptionError(f"mass must be positive and finite, got {self.mass}")
        if np.shape(self.com) != (3,) or inertia.shape != (3, 3):
            raise RobotDescriptionError("com must have 3 entries and inertia must be 3x3")
        if not np.allclose(inertia, inertia.T):
            raise RobotDescriptionError("inertia must be symmetric")
        if np.linalg.eigvalsh(inertia).min() <= 0:
            raise RobotDescriptionError("inertia must be positive definite")


@dataclass(frozen=True)
class DHLink:
    """A revolute-z joint with its DH row, the link it moves and its limits (+-inf: none).

    ``position`` is (q_min, q_max), rad; ``velocity`` rad/s, ``acceleration`` rad/s^2, ``torque`` N m.
    """

    name: str
    dh: DHRow
    body: RigidBody
    position: tuple[float, float] = (-math.inf, math.inf)
    velocity: float = math.inf
    acceleration: float = math.inf
    torque: float = math.inf


@dataclass(frozen=True)
class RobotDescription:
    """A free-floating manipulator: base body, mount pose and a chain of DH links, or a URDF.

    Exactly one of ``links`` (DH chain) and ``urdf_path`` is used. For a URDF:

    - ``joints`` are the arm joints the resolvers move, in kinematic order (the robot file's
      ``joints``, by default the movable joints on the chain from the root link to ``end_effector``);
      every other movable joint is locked at its ``locked`` value (default its neutral, 0) by
      Pinocchio's reduced-model builder;
    - with ``base``, the URDF's root link is fixed to that spacecraft body at the mount pose and the
      free-flyer joint is the base's; without it the root link itself floats.

    ``stribeck_velocity`` is v_s: one value (rad/s) for every joint, or a tuple of one per arm
    joint (rad/s, m/s for a prismatic joint) when they differ. ``limit_overrides`` replace the URDF's ``<limit>``
    values per joint; ``defaults`` are scenario fields for a simulation of this robot.
    """

    name: str
    description: str
    stribeck_velocity: float | tuple[float, ...] = PAPER_STRIBECK_VELOCITY
    base: RigidBody | None = None
    mount_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    links: tuple[DHLink, ...] = field(default_factory=tuple)
    urdf_path: str | None = None
    end_effector: str = "end_effector"
    joints: tuple[str, ...] = ()
    locked: tuple[tuple[str, float], ...] = ()
    limit_overrides: tuple[tuple[str, tuple[tuple[str, float], ...]], ...] = ()
    defaults: tuple[tuple[str, object], ...] = ()

    @property
    def source(self) -> str:
        return "urdf" if self.urdf_path else "dh"

    @property
    def dof(self) -> int:
        """Number of arm joints: DH rows, or the URDF joints the resolvers move."""
        if not self.urdf_path:
            return len(self.links)
        return len(self.arm_joints)

    @property
    def arm_joints(self) -> tuple[str, ...]:
        """Names of the arm joints, in configuration order."""
        if not self.urdf_path:
            return tuple(link.name for link in self.links)
        return self.joints or chain_joints(urdf_tree(self.urdf_path), self.end_effector)

    @property
    def joint_types(self) -> tuple[str, ...]:
        """``revolute`` or ``prismatic`` per arm joint (a URDF ``continuous`` joint is revolute)."""
        if not self.urdf_path:
            return ("revolute",) * len(self.links)
        return urdf_joint_types(urdf_tree(self.urdf_path), self.arm_joints)

    @property
    def scenario_defaults(self) -> dict:
        """The robot file's ``[defaults]``: scenario fields (q0, target_pose, ...) as a new dict."""
        return {key: value for key, value in self.defaults}

    @property
    def limits(self) -> JointLimits:
        """The joints' limits: each DH link's ``limits`` table, or the URDF's ``<limit>`` elements
        with the robot file's ``[limits.<joint>]`` tables over them."""
        if self.urdf_path:
            return urdf_limits(self.urdf_path, self.arm_joints, dict(self.limit_overrides))
        links = self.links
        return JointLimits(
            position_lower=tuple(link.position[0] for link in links),
            position_upper=tuple(link.position[1] for link in links),
            velocity=tuple(link.velocity for link in links),
            acceleration=tuple(link.acceleration for link in links),
            torque=tuple(link.torque for link in links),
        )
