"""Robot descriptions as data: a modified-DH table with inertial parameters, or a URDF.

A :class:`RobotDescription` is the constant, serialisable description of a free-floating
manipulator; :mod:`solvers.model` turns it into a Pinocchio model once.

DH convention (Craig's *modified* DH, as the paper's Table 1 must be read): row ``i`` holds
``(alpha_{i-1}, a_{i-1}, theta_offset_i, d_i)`` and joint ``i`` is placed in joint ``i-1``'s frame at

    ^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_offset_i) Tz(d_i) Rz(theta_i),

with the mount pose ``Sigma_0`` pre-multiplying joint 1's placement. Every joint is revolute
about its local z axis; link ``i``'s mass, CoM and inertia about the CoM are in joint ``i``'s frame.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROBOTS_DIR = Path(__file__).parent / "robots"
DEFAULT_ROBOT = "paper_arm"
#: Paper section 4.2: |theta_dot_limit| = 0.2 deg/s.
PAPER_STRIBECK_VELOCITY = float(np.deg2rad(0.2))


class RobotDescriptionError(ValueError):
    """A robot description is malformed (missing key, wrong shape, non-physical inertia)."""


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


#: The kinds of joint limit, in the order and with the names of the wire's ``limits`` block.
LIMIT_KINDS = ("position_lower", "position_upper", "velocity", "acceleration", "torque")


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits of an arm, SI: rad, rad/s, rad/s^2, N m; +-inf where a joint has none.

    Attributes:
        position_lower, position_upper: q_min <= q <= q_max, rad (-inf / +inf: no position limit,
            e.g. a continuous joint).
        velocity: |theta_dot_i| <= velocity_i, rad/s (> 0).
        acceleration: |theta_ddot_i| <= acceleration_i, rad/s^2 (> 0); carried, not enforced by
            the resolvers (a single resolve has no command history to bound it with).
        torque: |tau_i| <= torque_i, N m (> 0); carried, not enforced (needs the dynamics).

    Raises :class:`RobotDescriptionError` naming the kind and joint when a value is NaN, a lower
    limit exceeds its upper one, or a rate/torque limit is not positive.
    """

    position_lower: tuple[float, ...]
    position_upper: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    torque: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.position_lower)
        for kind in LIMIT_KINDS:
            values = tuple(float(v) for v in getattr(self, kind))
            object.__setattr__(self, kind, values)
            if len(values) != n:
                raise RobotDescriptionError(f"limits.{kind} must have {n} entries, got {len(values)}")
            for i, value in enumerate(values):
                if math.isnan(value):
                    raise RobotDescriptionError(f"limits.{kind}[{i}] must be a number, got NaN")
                if kind in ("velocity", "acceleration", "torque") and not value > 0.0:
                    raise RobotDescriptionError(f"limits.{kind}[{i}] must be > 0, got {value!r}")
        for i, (lower, upper) in enumerate(zip(self.position_lower, self.position_upper)):
            if not lower <= upper or lower == math.inf or upper == -math.inf:
                raise RobotDescriptionError(
                    f"limits.position_lower[{i}] = {lower!r} must not exceed limits.position_upper[{i}] = {upper!r}"
                )

    @classmethod
    def unlimited(cls, dof: int) -> "JointLimits":
        """No limit of any kind on ``dof`` joints."""
        return cls((-math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof, (math.inf,) * dof)

    @property
    def dof(self) -> int:
        return len(self.position_lower)

    @functools.cached_property
    def kinematic_rows(self) -> np.ndarray:
        """``[position_lower; position_upper; velocity]`` as one (3, n) array, made once (read-only):
        the limits the velocity box is built from (:func:`solvers.limits.velocity_bounds`)."""
        rows = np.array([self.position_lower, self.position_upper, self.velocity])
        rows.flags.writeable = False
        return rows

    def tightened(self, changes: dict[str, list[float] | tuple[float, ...] | None]) -> "JointLimits":
        """These limits with some kinds replaced by tighter per-joint values (never looser).

        ``changes`` maps a kind of :data:`LIMIT_KINDS` to n values (None leaves the kind as it is).
        Raises :class:`LimitLooseningError` naming the kind and joint when a value would loosen a
        limit (a lower position limit below the robot's, any other above it), and
        :class:`RobotDescriptionError` for a wrong length or an inconsistent result.
        """
        values = {kind: getattr(self, kind) for kind in LIMIT_KINDS}
        for kind, new in changes.items():
            if new is None:
                continue
            if kind not in values:
                raise RobotDescriptionError(f"unknown limit kind {kind!r}; one of {', '.join(LIMIT_KINDS)}")
            new = tuple(float(v) for v in new)
            if len(new) != self.dof:
                raise RobotDescriptionError(f"limits.{kind} must have {self.dof} entries, got {len(new)}")
            for i, (old, value) in enumerate(zip(values[kind], new)):
                looser = value < old if kind == "position_lower" else value > old
                if looser:
                    raise LimitLooseningError(kind, i, value, old)
            values[kind] = new
        return JointLimits(**values)


class LimitLooseningError(RobotDescriptionError):
    """A requested limit is looser than the robot's: a request may only tighten limits."""

    def __init__(self, kind: str, joint: int, requested: float, robot_value: float):
        bound = "below" if kind == "position_lower" else "above"
        super().__init__(
            f"{kind}[{joint}] = {requested!r} is {bound} the robot's limit {robot_value!r}: "
            "a request may tighten the robot's limits, never loosen them"
        )
        self.kind, self.joint = kind, joint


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
    from xml.etree import ElementTree  # only URDF descriptions need it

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
    from xml.etree import ElementTree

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


def _vec3(value, what: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise RobotDescriptionError(f"{what} must be 3 finite numbers")
    return tuple(float(v) for v in arr)


def _body(table, what: str) -> RigidBody:
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with mass, com and inertia")
    if what == "base":
        _check_keys(table, ("mass", "com", "inertia"), what)
    try:
        inertia = np.asarray(table["inertia"], dtype=float)
        return RigidBody(
            mass=float(table["mass"]),
            com=_vec3(table.get("com", [0.0, 0.0, 0.0]), f"{what}.com"),
            inertia=tuple(tuple(float(v) for v in row) for row in np.atleast_2d(inertia)),
        )
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None


def _dh_row(table, what: str) -> DHRow:
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with alpha, a, theta_offset, d")
    _check_keys(table, ("alpha", "a", "theta_offset", "d"), what)
    try:
        values = {key: float(table[key]) for key in ("alpha", "a", "theta_offset", "d")}
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None
    if not all(np.isfinite(list(values.values()))):
        raise RobotDescriptionError(f"{what}: values must be finite")
    return DHRow(**values)


def _stribeck_velocity(data: dict, joint_types: tuple[str, ...]) -> float | tuple[float, ...]:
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
        if not (_is_finite_number(value) and value > 0.0):
            raise RobotDescriptionError(f"{what} must be positive and finite ({unit}), got {value}")
        parsed.append(float(value))
    if not per_joint and "prismatic" in joint_types:
        raise RobotDescriptionError(
            "stribeck_velocity must be a per-joint list: joint "
            f"{joint_types.index('prismatic')} is prismatic and needs its own floor in m/s")
    if len(set(parsed)) == 1:
        return parsed[0]
    return tuple(parsed)


def _is_finite_number(value) -> bool:
    """A TOML int or float that is finite (TOML booleans are not numbers here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_keys(table: dict, allowed, what: str) -> None:
    """A typo in a robot file must not silently change the robot: unknown keys are errors."""
    unknown = [key for key in table if key not in allowed]
    if unknown:
        where = f"{what}: " if what else ""
        raise RobotDescriptionError(f"{where}unknown key {unknown[0]!r}; allowed: {', '.join(allowed)}")


#: Top-level keys of a robot file, by kind of description.
DH_KEYS = ("name", "description", "stribeck_velocity", "end_effector", "base", "mount", "links", "defaults")
URDF_KEYS = ("name", "description", "stribeck_velocity", "end_effector", "urdf", "joints", "locked", "base", "mount",
             "limits", "defaults")
#: Scenario fields a robot file's ``[defaults]`` may set (solvers.simulation.Scenario's names; the
#: run's v_s is the robot's ``stribeck_velocity``).
DEFAULT_KEYS = ("q0", "target_pose", "duration", "control_period", "window", "orientation_convention", "task",
                "clik_gain", "seed", "plant", "physics_step", "friction_scale", "position_limit_gain",
                "goal_position_tolerance", "goal_orientation_tolerance", "friction", "servo")


def _defaults(table, dof: int) -> tuple[tuple[str, object], ...]:
    """The ``[defaults]`` table: scenario fields, lists made tuples; q0 and target_pose checked
    here for length (the simulator checks every value when a run uses them)."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise RobotDescriptionError("defaults must be a table of scenario fields (q0, target_pose, ...)")
    _check_keys(table, DEFAULT_KEYS, "defaults")
    for key, length in (("q0", dof), ("target_pose", 6)):
        if key in table:
            value = table[key]
            if not isinstance(value, list) or len(value) != length or not all(_is_finite_number(v) for v in value):
                raise RobotDescriptionError(f"defaults.{key} must be {length} finite numbers")

    def frozen(value):
        if isinstance(value, list):
            return tuple(frozen(v) for v in value)
        if isinstance(value, dict):
            return dict(value)
        return value

    return tuple((key, frozen(value)) for key, value in table.items())


def _mount(data: dict) -> dict:
    mount = data.get("mount", {})
    if not isinstance(mount, dict):
        raise RobotDescriptionError("mount must be a table with position and rpy")
    _check_keys(mount, ("position", "rpy"), "mount")
    return {
        "mount_position": _vec3(mount.get("position", [0.0, 0.0, 0.0]), "mount.position"),
        "mount_rpy": _vec3(mount.get("rpy", [0.0, 0.0, 0.0]), "mount.rpy"),
    }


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
        if not _is_finite_number(value):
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
        overrides.append((joint, tuple(_limit_values(values, f"limits.{joint}").items())))
    return tuple(overrides)


def _urdf_robot(data: dict, name: str, description: str) -> RobotDescription:
    """A URDF robot file: the URDF, the arm joints, the locked ones, base, mount, limits, defaults."""
    _check_keys(data, URDF_KEYS, "")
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
        stribeck_velocity=_stribeck_velocity(data, joint_types),
        base=_body(data["base"], "base") if "base" in data else None,
        urdf_path=urdf_path,
        end_effector=end_effector,
        joints=joints,
        locked=locked,
        limit_overrides=overrides,
        defaults=_defaults(data.get("defaults"), len(joints)),
        **_mount(data),
    )
    if "mount" in data and robot.base is None:
        raise RobotDescriptionError("mount needs a [base]: the mount pose places the URDF's root link on the base body")
    robot.limits  # noqa: B018 - checks the limits now (overrides included), not at first use
    return robot


def _limit_values(table, what: str) -> dict[str, float]:
    """A ``limits`` table of a robot file: the kinds it gives (:data:`LIMIT_KINDS`), as floats.
    Ranges and lower <= upper are checked by :class:`JointLimits` once the limits are built."""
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


def _link_limits(table, what: str) -> dict:
    """A DH link's optional ``limits`` table: position_lower/upper (rad), velocity (rad/s),
    acceleration (rad/s^2), torque (N m); an omitted key is no limit of that kind."""
    if table is None:
        return {}
    values = _limit_values(table, what)
    lower, upper = values.get("position_lower", -math.inf), values.get("position_upper", math.inf)
    return {"position": (lower, upper), **{k: values[k] for k in ("velocity", "acceleration", "torque") if k in values}}


def robot_from_dict(data: dict) -> RobotDescription:
    """Build a description from the TOML/JSON layout of ``robots/paper_arm.toml`` (DH) or of a
    URDF robot file (``urdf``, ``end_effector``, ``joints``, ``locked``, ``[base]``, ``[mount]``,
    ``[limits.<joint>]``, ``[defaults]``; docs/robots.md).

    Raises :class:`RobotDescriptionError` naming the offending key (an unknown key included).
    """
    if not isinstance(data, dict):
        raise RobotDescriptionError("a robot description must be a table")
    if "name" not in data:
        raise RobotDescriptionError("missing key 'name'")
    name = str(data["name"])
    description = str(data.get("description", ""))
    if "urdf" in data:
        return _urdf_robot(data, name, description)
    _check_keys(data, DH_KEYS, "")
    links = data.get("links")
    if not isinstance(links, list) or not links:
        raise RobotDescriptionError("a DH robot needs 'links': a non-empty list of DH rows with inertial data")
    parsed = []
    for i, link in enumerate(links):
        what = f"links[{i}]"
        if not isinstance(link, dict):
            raise RobotDescriptionError(f"{what} must be a table")
        _check_keys(link, ("name", "dh", "mass", "com", "inertia", "limits"), what)
        if "dh" not in link:
            raise RobotDescriptionError(f"{what}: missing key 'dh'")
        parsed.append(
            DHLink(
                name=str(link.get("name", f"joint{i + 1}")),
                dh=_dh_row(link["dh"], f"{what}.dh"),
                body=_body(link, what),
                **_link_limits(link.get("limits"), f"{what}.limits"),
            )
        )
    names = [link.name for link in parsed]
    if len(set(names)) != len(names):
        raise RobotDescriptionError(f"link names must be unique, got {names}")
    if "base" not in data:
        raise RobotDescriptionError("missing key 'base' (the free-floating base body)")
    robot = RobotDescription(
        name=name,
        description=description,
        stribeck_velocity=_stribeck_velocity(data, ("revolute",) * len(parsed)),
        base=_body(data["base"], "base"),
        links=tuple(parsed),
        end_effector=str(data.get("end_effector", "end_effector")),
        defaults=_defaults(data.get("defaults"), len(parsed)),
        **_mount(data),
    )
    robot.limits  # noqa: B018 - checks the links' limits now (ranges, lower <= upper), not at first use
    return robot


def load_robot(path: str | Path) -> RobotDescription:
    """Load a description from a TOML file (DH table, or a pointer to a URDF).

    A relative ``urdf`` path is taken relative to the TOML file. Raises
    :class:`RobotDescriptionError` naming the file when it cannot be read or parsed.
    """
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise RobotDescriptionError(f"cannot read robot file {str(path)!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotDescriptionError(f"{path.name}: invalid TOML: {exc}") from None
    if "urdf" in data and not Path(str(data["urdf"])).is_absolute():
        data["urdf"] = str((path.parent / str(data["urdf"])).resolve())
    try:
        return robot_from_dict(data)
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"{path.name}: {exc}") from None


def builtin_robots() -> dict[str, RobotDescription]:
    """The descriptions shipped in ``solvers/robots/*.toml``, by name."""
    robots = {}
    for path in sorted(ROBOTS_DIR.glob("*.toml")):
        robot = load_robot(path)
        robots[robot.name] = robot
    return robots


def builtin_robot(name: str) -> RobotDescription:
    """One shipped description by name; the error lists the available names."""
    robots = builtin_robots()
    try:
        return robots[name]
    except KeyError:
        raise RobotDescriptionError(f"unknown robot {name!r}; built-in robots: {', '.join(sorted(robots))}") from None


def paper_arm() -> RobotDescription:
    """The paper's 7-DOF arm (section 4.1, Tables 1 and 2)."""
    return load_robot(ROBOTS_DIR / "paper_arm.toml")


def dh_placement(row: DHRow) -> np.ndarray:
    """4x4 homogeneous ``Rx(alpha) Tx(a) Rz(theta_offset) Tz(d)`` of one modified-DH row."""
    ca, sa = np.cos(row.alpha), np.sin(row.alpha)
    ct, st = np.cos(row.theta_offset), np.sin(row.theta_offset)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    rot_z = np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]])
    transform = np.eye(4)
    transform[:3, :3] = rot_x @ rot_z
    # Rx(alpha) Tx(a) Rz Tz(d): Tx commutes with Rx, and Tz(d) is applied in the rotated frame.
    transform[:3, 3] = np.array([row.a, 0.0, 0.0]) + transform[:3, :3] @ np.array([0.0, 0.0, row.d])
    return transform


def _finite_or(value: float, default: float) -> float:
    return float(value) if math.isfinite(value) else float(default)


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll), the URDF / Pinocchio rpy convention."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def matrix_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`rpy_matrix` (pitch in [-pi/2, pi/2]).

    At pitch = +-pi/2 (gimbal lock, e.g. the paper's Rx(pi/2) Rz(pi/2) rows) roll and yaw are not
    separable; yaw is set to 0 and roll read from R = Ry(pitch) Rx(roll).
    """
    cos_pitch = float(np.hypot(rotation[0, 0], rotation[1, 0]))
    pitch = float(np.arctan2(-rotation[2, 0], cos_pitch))
    if cos_pitch < 1e-9:
        return float(np.arctan2(-rotation[1, 2], rotation[1, 1])), pitch, 0.0
    roll = float(np.arctan2(rotation[2, 1], rotation[2, 2]))
    yaw = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return roll, pitch, yaw


def dh_to_urdf(robot: RobotDescription, joint_limit: float = 2.0 * np.pi) -> str:
    """The DH robot as URDF text whose root link is the free-floating base.

    Joint ``i``'s origin is its DH placement (the mount pre-multiplies joint 1's), axis z; link
    ``i``'s inertial block is its CoM and inertia about the CoM in the joint frame; the end
    effector is a massless link on a fixed joint at DH frame n. Each joint's ``<limit>`` carries
    its DH link's limits (:func:`urdf_limits` reads them back); a joint without a position limit
    gets +-``joint_limit`` (URDF requires one; Pinocchio reads ``continuous`` joints as
    2-coordinate joints, which the free-floating model does not take), one without a velocity or
    torque limit gets 0, URDF's "unspecified".
    """
    if robot.source != "dh" or robot.base is None:
        raise RobotDescriptionError(f"{robot.name!r} is not a DH robot")

    def fmt(values) -> str:
        return " ".join(repr(float(v)) for v in values)

    def inertial(body: RigidBody) -> str:
        inertia = np.asarray(body.inertia)
        return (
            f'    <inertial>\n      <origin xyz="{fmt(body.com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{body.mass!r}"/>\n'
            f'      <inertia ixx="{float(inertia[0, 0])!r}" ixy="{float(inertia[0, 1])!r}" '
            f'ixz="{float(inertia[0, 2])!r}" iyy="{float(inertia[1, 1])!r}" iyz="{float(inertia[1, 2])!r}" '
            f'izz="{float(inertia[2, 2])!r}"/>\n'
            "    </inertial>\n"
        )

    mount = np.eye(4)
    mount[:3, :3] = rpy_matrix(*robot.mount_rpy)
    mount[:3, 3] = robot.mount_position
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {robot.name}: generated by solvers.robot.dh_to_urdf from the modified-DH description. -->",
        f'<robot name="{robot.name}">',
        f'  <link name="base">\n{inertial(robot.base)}  </link>',
    ]
    parent = "base"
    for i, link in enumerate(robot.links):
        placement = dh_placement(link.dh)
        if i == 0:
            placement = mount @ placement
        child = f"link{i + 1}"
        lines += [
            f'  <joint name="{link.name}" type="revolute">',
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>',
            f'    <origin xyz="{fmt(placement[:3, 3])}" rpy="{fmt(matrix_rpy(placement[:3, :3]))}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_finite_or(link.position[0], -joint_limit)!r}" '
            f'upper="{_finite_or(link.position[1], joint_limit)!r}" effort="{_finite_or(link.torque, 0.0)!r}" '
            f'velocity="{_finite_or(link.velocity, 0.0)!r}"/>',
            "  </joint>",
            f'  <link name="{child}">\n{inertial(link.body)}  </link>',
        ]
        parent = child
    lines += [
        f'  <joint name="{robot.end_effector}_joint" type="fixed">',
        f'    <parent link="{parent}"/>\n    <child link="{robot.end_effector}"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{robot.end_effector}"/>',
        "</robot>",
        "",
    ]
    return "\n".join(lines)
