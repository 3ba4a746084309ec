"""Robot descriptions as data: a modified-DH table with inertial parameters, or a URDF.

A :class:`RobotDescription` is the constant, serialisable description of a free-floating
manipulator; :mod:`solvers.model` turns it into a Pinocchio model once. The robot files this
package reads are in ``solvers/robots/`` (data, not code).

DH convention (Craig's *modified* DH, as the paper's Table 1 must be read): row ``i`` holds
``(alpha_{i-1}, a_{i-1}, theta_offset_i, d_i)`` and joint ``i`` is placed in joint ``i-1``'s frame at

    ^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_offset_i) Tz(d_i) Rz(theta_i),

with the mount pose ``Sigma_0`` pre-multiplying joint 1's placement. Every joint is revolute
about its local z axis; link ``i``'s mass, CoM and inertia about the CoM are in joint ``i``'s frame.

One concept a module:

- :mod:`.errors`: :class:`RobotDescriptionError`, which every reader raises naming the key;
- :mod:`.description`: the dataclasses (:class:`RobotDescription`, :class:`DHLink`, :class:`DHRow`,
  :class:`RigidBody`);
- :mod:`.limits`: :class:`JointLimits` and how a request tightens them;
- :mod:`.geometry`: a DH row's placement and the roll-pitch-yaw convention;
- :mod:`.urdf`: reading a URDF (joint tree, chain, ``<limit>`` values, the text Pinocchio parses);
- :mod:`.urdf_export`: writing a DH robot as URDF;
- :mod:`.files`, :mod:`.urdf_files`, :mod:`.tables`: robot files (TOML) of either kind, and the
  robots shipped with the package.
"""

from .description import (
    PAPER_STRIBECK_VELOCITY,
    DHLink,
    DHRow,
    RigidBody,
    RobotDescription,
)
from .errors import RobotDescriptionError
from .files import (
    DEFAULT_ROBOT,
    ROBOTS_DIR,
    builtin_robot,
    builtin_robots,
    load_robot,
    paper_arm,
    robot_from_dict,
)
from .geometry import dh_placement, matrix_rpy, rpy_matrix
from .limits import LIMIT_KINDS, JointLimits, LimitLooseningError
from .urdf import (
    MOVABLE_URDF_JOINTS,
    UrdfJoint,
    UrdfTree,
    chain_joints,
    urdf_joint_types,
    urdf_limits,
    urdf_model_xml,
    urdf_tree,
)
from .urdf_export import dh_to_urdf

__all__ = [
    "DEFAULT_ROBOT", "DHLink", "DHRow", "JointLimits", "LIMIT_KINDS", "LimitLooseningError", "MOVABLE_URDF_JOINTS",
    "PAPER_STRIBECK_VELOCITY", "ROBOTS_DIR", "RigidBody", "RobotDescription", "RobotDescriptionError", "UrdfJoint",
    "UrdfTree", "builtin_robot", "builtin_robots", "chain_joints", "dh_placement", "dh_to_urdf", "load_robot",
    "matrix_rpy", "paper_arm", "robot_from_dict", "rpy_matrix", "urdf_joint_types", "urdf_limits", "urdf_model_xml",
    "urdf_tree",
]
