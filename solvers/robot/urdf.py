"""Reading a URDF: its joint tree, the arm's chain in it, its ``<limit>`` values, and its text as
Pinocchio's parser is given it. Meshes are never read: the kinematic and inertial model needs none.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

from .errors import RobotDescriptionError
from .limits import LIMIT_KINDS, JointLimits

#: URDF joint types that move (``floating`` and ``planar`` joints are not supported).
MOVABLE_URDF_JOINTS = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF: its type, parent and child links, and its ``<limit>`` values
    (NaN where the file gives none)."""

    name: str
    type: str
    parent: str
    child: str
    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class UrdfTree:
    """The joint tree of a URDF (what the robot file's joint choices are checked against)."""

    path: str
    root: str
    links: tuple[str, ...]
    joints: dict[str, UrdfJoint]

    @property
    def movable(self) -> tuple[str, ...]:
        """Names of the movable joints, in file order."""
        return tuple(name for name, joint in self.joints.items() if joint.type in MOVABLE_URDF_JOINTS)


@functools.lru_cache(maxsize=64)
def _urdf_tree_cached(urdf_path: str, mtime_ns: int) -> UrdfTree:
    from xml.etree import (
        ElementTree,  # imported when a URDF is read: a DH robot never needs the parser (~5 ms)
    )

    try:
        root = ElementTree.parse(urdf_path).getroot()
    except (OSError, ElementTree.ParseError) as exc:
        raise RobotDescriptionError(f"cannot read URDF {urdf_path!r}: {exc}") from None
    name = Path(urdf_path).name
    links = tuple(link.get("name") for link in root.findall("link"))
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        joint_name = element.get("name")
        parent, child = element.find("parent"), element.find("child")
        if joint_name is None or parent is None or child is None:
            raise RobotDescriptionError(f"URDF {name}: a <joint> needs a name, a <parent> and a <child>")
        what = f"URDF {name}: joint {joint_name!r} <limit>"
        limit = element.find("limit")
        values = [math.nan] * 4
        if limit is not None:
            values = [_urdf_number(limit, attribute, what) for attribute in ("lower", "upper", "velocity", "effort")]
        joints[joint_name] = UrdfJoint(joint_name, element.get("type", ""), parent.get("link"), child.get("link"), *values)
    children = {joint.child for joint in joints.values()}
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise RobotDescriptionError(f"URDF {name}: needs exactly one root link (a link no joint moves), found {roots}")
    return UrdfTree(urdf_path, roots[0], links, joints)


def urdf_tree(urdf_path: str) -> UrdfTree:
    """The URDF's joint tree, parsed once per file version (meshes are never read)."""
    try:
        mtime = Path(urdf_path).stat().st_mtime_ns
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read URDF {urdf_path!r}: {exc.strerror or exc}") from None
    return _urdf_tree_cached(str(urdf_path), mtime)


def urdf_joint_types(tree: UrdfTree, joints: tuple[str, ...]) -> tuple[str, ...]:
    """``revolute`` (revolute and continuous) or ``prismatic`` per joint."""
    return tuple("prismatic" if tree.joints[name].type == "prismatic" else "revolute" for name in joints)


def chain_joints(tree: UrdfTree, end_effector: str) -> tuple[str, ...]:
    """The movable joints from the root link to ``end_effector`` (a link, or a joint's frame), root first."""
    if end_effector in tree.joints:
        link, chain = tree.joints[end_effector].parent, [tree.joints[end_effector]]
    elif end_effector in tree.links:
        link, chain = end_effector, []
    else:
        raise RobotDescriptionError(
            f"URDF {Path(tree.path).name} has no link or joint named {end_effector!r} (end_effector); "
            f"links: {', '.join(sorted(tree.links))}"
        )
    by_child = {joint.child: joint for joint in tree.joints.values()}
    while link in by_child:
        chain.append(by_child[link])
        link = by_child[link].parent
    return tuple(joint.name for joint in reversed(chain) if joint.type in MOVABLE_URDF_JOINTS)


def _urdf_number(element, attribute: str, what: str) -> float:
    text = element.get(attribute)
    if text is None:
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise RobotDescriptionError(f"{what}: {attribute}={text!r} is not a number") from None


def urdf_limits(urdf_path: str, joints: tuple[str, ...] | None = None,
                overrides: dict | None = None) -> JointLimits:
    """Limits of ``joints`` (default: every movable joint) from their ``<limit lower upper velocity
    effort>`` (URDF units: rad or m, rad/s or m/s, N m or N), then the robot file's ``overrides``
    (joint name -> {kind: value}).

    A missing ``<limit>`` or attribute, and ``velocity``/``effort`` of 0 (URDF's "unspecified"),
    mean no limit of that kind; a ``continuous`` joint has no position limit whatever its
    ``<limit>`` says. URDF has no acceleration limit.
    """
    tree = urdf_tree(urdf_path)
    joints = tree.movable if joints is None else joints
    overrides = overrides or {}
    kinds: dict[str, list[float]] = {kind: [] for kind in LIMIT_KINDS}
    for name in joints:
        joint = tree.joints[name]
        continuous = joint.type == "continuous"
        values = {
            "position_lower": -math.inf if continuous or math.isnan(joint.lower) else joint.lower,
            "position_upper": math.inf if continuous or math.isnan(joint.upper) else joint.upper,
            "velocity": joint.velocity if joint.velocity > 0.0 else math.inf,
            "acceleration": math.inf,
            "torque": joint.effort if joint.effort > 0.0 else math.inf,
        }
        values.update(dict(overrides.get(name, ())))
        for kind in LIMIT_KINDS:
            kinds[kind].append(values[kind])
    try:
        return JointLimits(**kinds)
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"URDF {Path(urdf_path).name}: {exc}") from None


def urdf_model_xml(urdf_path: str) -> str:
    """The URDF's text for Pinocchio's parser, with every ``continuous`` joint read as ``revolute``.

    Pinocchio models a continuous joint with two coordinates (cos, sin); as an arm joint it is one
    angle like any revolute joint (its position limit is none, :func:`urdf_limits`), so the angle
    is what ``q`` carries. Meshes are not read: the kinematic and inertial model needs none.
    """
    from xml.etree import (
        ElementTree,  # as in _urdf_tree_cached: only a URDF robot needs the parser
    )

    root = ElementTree.parse(urdf_path).getroot()
    for joint in root.findall("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ElementTree.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
            limit.set("lower", "-1e10")
            limit.set("upper", "1e10")
    return ElementTree.tostring(root, encoding="unicode")
