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


@dataclass(frozen=True)
class DHLink:
    """A revolute-z joint with its DH row and the link it moves."""

    name: str
    dh: DHRow
    body: RigidBody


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


def _vec3(value, what: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise RobotDescriptionError(f"{what} must be 3 finite numbers")
    return tuple(float(v) for v in arr)


def _body(table: dict, what: str) -> RigidBody:
    try:
        return RigidBody(
            mass=float(table["mass"]),
            com=_vec3(table.get("com", [0.0, 0.0, 0.0]), f"{what}.com"),
            inertia=tuple(tuple(float(v) for v in row) for row in table["inertia"]),
        )
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None


def robot_from_dict(data: dict) -> RobotDescription:
    """Build a description from the TOML/JSON layout of ``robots/paper_arm.toml``."""
    try:
        if "urdf" in data:
            return RobotDescription(
                name=str(data["name"]),
                description=str(data.get("description", "")),
                stribeck_velocity=float(data.get("stribeck_velocity", PAPER_STRIBECK_VELOCITY)),
                urdf_path=str(data["urdf"]),
                end_effector=str(data.get("end_effector", "end_effector")),
            )
        links = tuple(
            DHLink(
                name=str(link.get("name", f"joint{i + 1}")),
                dh=DHRow(**{k: float(link["dh"][k]) for k in ("alpha", "a", "theta_offset", "d")}),
                body=_body(link, f"links[{i}]"),
            )
            for i, link in enumerate(data["links"])
        )
        mount = data.get("mount", {})
        return RobotDescription(
            name=str(data["name"]),
            description=str(data.get("description", "")),
            stribeck_velocity=float(data.get("stribeck_velocity", PAPER_STRIBECK_VELOCITY)),
            base=_body(data["base"], "base"),
            mount_position=_vec3(mount.get("position", [0.0, 0.0, 0.0]), "mount.position"),
            mount_rpy=_vec3(mount.get("rpy", [0.0, 0.0, 0.0]), "mount.rpy"),
            links=links,
        )
    except KeyError as exc:
        raise RobotDescriptionError(f"missing key {exc}") from None
    except (TypeError, ValueError) as exc:
        if isinstance(exc, RobotDescriptionError):
            raise
        raise RobotDescriptionError(str(exc)) from None


def load_robot(path: str | Path) -> RobotDescription:
    """Load a description from a TOML file (DH table, or a pointer to a URDF)."""
    path = Path(path)
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    if "urdf" in data and not Path(data["urdf"]).is_absolute():
        data["urdf"] = str((path.parent / data["urdf"]).resolve())
    return robot_from_dict(data)


def builtin_robots() -> dict[str, RobotDescription]:
    """The descriptions shipped in ``solvers/robots/*.toml``, by name."""
    robots = {}
    for path in sorted(ROBOTS_DIR.glob("*.toml")):
        robot = load_robot(path)
        robots[robot.name] = robot
    return robots


def paper_arm() -> RobotDescription:
    """The paper's 7-DOF arm (section 4.1, Tables 1 and 2)."""
    return load_robot(ROBOTS_DIR / "paper_arm.toml")
