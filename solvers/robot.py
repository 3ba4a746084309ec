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

    Exactly one of ``links`` (DH chain) and ``urdf_path`` is used. For a URDF, its root link is
    the free-floating base and ``end_effector`` names the frame whose twist is tracked.
    """

    name: str
    description: str
    stribeck_velocity: float = PAPER_STRIBECK_VELOCITY
    base: RigidBody | None = None
    mount_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    links: tuple[DHLink, ...] = field(default_factory=tuple)
    urdf_path: str | None = None
    end_effector: str = "end_effector"

    @property
    def source(self) -> str:
        return "urdf" if self.urdf_path else "dh"

    @property
    def dof(self) -> int:
        """Number of arm joints: DH rows, or the URDF's revolute and prismatic joints."""
        if not self.urdf_path:
            return len(self.links)
        return len(_urdf_joints(self.urdf_path))

    @property
    def limits(self) -> JointLimits:
        """The joints' limits: each DH link's ``limits`` table, or the URDF's ``<limit>`` elements."""
        if self.urdf_path:
            return urdf_limits(self.urdf_path)
        links = self.links
        return JointLimits(
            position_lower=tuple(link.position[0] for link in links),
            position_upper=tuple(link.position[1] for link in links),
            velocity=tuple(link.velocity for link in links),
            acceleration=tuple(link.acceleration for link in links),
            torque=tuple(link.torque for link in links),
        )


def _urdf_joints(urdf_path: str) -> list:
    """The URDF's movable joints that become arm joints (revolute and prismatic), in file order."""
    from xml.etree import ElementTree  # only URDF descriptions need it

    try:
        root = ElementTree.parse(urdf_path).getroot()
    except (OSError, ElementTree.ParseError) as exc:
        raise RobotDescriptionError(f"cannot read URDF {urdf_path!r}: {exc}") from None
    return [joint for joint in root.iter("joint") if joint.get("type") in ("revolute", "prismatic")]


def _urdf_number(element, attribute: str, what: str) -> float:
    text = element.get(attribute)
    if text is None:
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise RobotDescriptionError(f"{what}: {attribute}={text!r} is not a number") from None


def urdf_limits(urdf_path: str) -> JointLimits:
    """Limits from each arm joint's ``<limit lower upper velocity effort>`` (URDF units: rad, rad/s, N m).

    A missing ``<limit>`` or attribute, and ``velocity``/``effort`` of 0 (URDF's "unspecified"),
    mean no limit of that kind. URDF has no acceleration limit. ``continuous`` joints have no
    position limit, but they are not arm joints here (Pinocchio models them with two coordinates).
    """
    kinds: dict[str, list[float]] = {kind: [] for kind in LIMIT_KINDS}
    for joint in _urdf_joints(urdf_path):
        what = f"URDF joint {joint.get('name')!r} <limit>"
        limit = joint.find("limit")
        lower = upper = velocity = effort = math.nan
        if limit is not None:
            lower, upper = _urdf_number(limit, "lower", what), _urdf_number(limit, "upper", what)
            velocity, effort = _urdf_number(limit, "velocity", what), _urdf_number(limit, "effort", what)
        kinds["position_lower"].append(-math.inf if math.isnan(lower) else lower)
        kinds["position_upper"].append(math.inf if math.isnan(upper) else upper)
        kinds["velocity"].append(velocity if velocity > 0.0 else math.inf)
        kinds["torque"].append(effort if effort > 0.0 else math.inf)
        kinds["acceleration"].append(math.inf)
    try:
        return JointLimits(**kinds)
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"URDF {Path(urdf_path).name}: {exc}") from None


def _vec3(value, what: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise RobotDescriptionError(f"{what} must be 3 finite numbers")
    return tuple(float(v) for v in arr)


def _body(table, what: str) -> RigidBody:
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with mass, com and inertia")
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
    try:
        values = {key: float(table[key]) for key in ("alpha", "a", "theta_offset", "d")}
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None
    if not all(np.isfinite(list(values.values()))):
        raise RobotDescriptionError(f"{what}: values must be finite")
    return DHRow(**values)


def _stribeck_velocity(data: dict) -> float:
    try:
        value = float(data.get("stribeck_velocity", PAPER_STRIBECK_VELOCITY))
    except (TypeError, ValueError):
        raise RobotDescriptionError("stribeck_velocity must be a number (rad/s)") from None
    if not (value > 0.0 and np.isfinite(value)):
        raise RobotDescriptionError(f"stribeck_velocity must be positive and finite (rad/s), got {value}")
    return value


def _link_limits(table, what: str) -> dict:
    """A DH link's optional ``limits`` table: position_lower/upper (rad), velocity (rad/s),
    acceleration (rad/s^2), torque (N m); an omitted key is no limit of that kind."""
    if table is None:
        return {}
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
    # ranges and lower <= upper are checked by JointLimits, when robot_from_dict builds them
    lower, upper = values.get("position_lower", -math.inf), values.get("position_upper", math.inf)
    return {"position": (lower, upper), **{k: values[k] for k in ("velocity", "acceleration", "torque") if k in values}}


def robot_from_dict(data: dict) -> RobotDescription:
    """Build a description from the TOML/JSON layout of ``robots/paper_arm.toml``.

    A URDF robot is ``{name, urdf = "path", end_effector = "frame", stribeck_velocity?}``.
    Raises :class:`RobotDescriptionError` naming the offending key.
    """
    if not isinstance(data, dict):
        raise RobotDescriptionError("a robot description must be a table")
    if "name" not in data:
        raise RobotDescriptionError("missing key 'name'")
    name = str(data["name"])
    description = str(data.get("description", ""))
    if "urdf" in data:
        return RobotDescription(
            name=name,
            description=description,
            stribeck_velocity=_stribeck_velocity(data),
            urdf_path=str(data["urdf"]),
            end_effector=str(data.get("end_effector", "end_effector")),
        )
    links = data.get("links")
    if not isinstance(links, list) or not links:
        raise RobotDescriptionError("a DH robot needs 'links': a non-empty list of DH rows with inertial data")
    parsed = []
    for i, link in enumerate(links):
        what = f"links[{i}]"
        if not isinstance(link, dict):
            raise RobotDescriptionError(f"{what} must be a table")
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
    mount = data.get("mount", {})
    if not isinstance(mount, dict):
        raise RobotDescriptionError("mount must be a table with position and rpy")
    robot = RobotDescription(
        name=name,
        description=description,
        stribeck_velocity=_stribeck_velocity(data),
        base=_body(data["base"], "base"),
        mount_position=_vec3(mount.get("position", [0.0, 0.0, 0.0]), "mount.position"),
        mount_rpy=_vec3(mount.get("rpy", [0.0, 0.0, 0.0]), "mount.rpy"),
        links=tuple(parsed),
        end_effector=str(data.get("end_effector", "end_effector")),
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
