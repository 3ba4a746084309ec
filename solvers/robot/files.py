"""Robot files: a description from a TOML file or its dict, and the robots shipped in ``solvers/robots/``.

A robot file is a modified-DH table with each link's inertial data (``robots/paper_arm.toml``),
or a pointer to a URDF with the joint choices (:mod:`.urdf_files`); docs/robots.md has both
layouts. Every error is a :class:`~.errors.RobotDescriptionError` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from .description import DHLink, DHRow, RobotDescription
from .errors import RobotDescriptionError
from .tables import (
    check_keys,
    read_body,
    read_defaults,
    read_limit_values,
    read_mount,
    read_stribeck_velocity,
)
from .urdf_files import urdf_robot

ROBOTS_DIR = Path(__file__).parent.parent / "robots"
DEFAULT_ROBOT = "paper_arm"
#: Top-level keys of a DH robot file.
DH_KEYS = ("name", "description", "stribeck_velocity", "end_effector", "base", "mount", "links", "defaults")
#: Keys of one ``[[links]]`` table of a DH robot file.
LINK_KEYS = ("name", "dh", "mass", "com", "inertia", "limits")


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
        return urdf_robot(data, name, description)
    return _dh_robot(data, name, description)


def _dh_robot(data: dict, name: str, description: str) -> RobotDescription:
    """A DH robot file: the links (DH rows, inertial data, limits), base, mount and defaults."""
    check_keys(data, DH_KEYS, "")
    links = _dh_links(data.get("links"))
    if "base" not in data:
        raise RobotDescriptionError("missing key 'base' (the free-floating base body)")
    robot = RobotDescription(
        name=name,
        description=description,
        stribeck_velocity=read_stribeck_velocity(data, ("revolute",) * len(links)),
        base=read_body(data["base"], "base"),
        links=links,
        end_effector=str(data.get("end_effector", "end_effector")),
        defaults=read_defaults(data.get("defaults"), len(links)),
        **read_mount(data),
    )
    robot.limits  # noqa: B018 - checks the links' limits now (ranges, lower <= upper), not at first use
    return robot


def _dh_links(links) -> tuple[DHLink, ...]:
    """The ``[[links]]`` tables: each a DH row with the link's mass, CoM, inertia and limits."""
    if not isinstance(links, list) or not links:
        raise RobotDescriptionError("a DH robot needs 'links': a non-empty list of DH rows with inertial data")
    parsed = []
    for i, link in enumerate(links):
        what = f"links[{i}]"
        if not isinstance(link, dict):
            raise RobotDescriptionError(f"{what} must be a table")
        check_keys(link, LINK_KEYS, what)
        if "dh" not in link:
            raise RobotDescriptionError(f"{what}: missing key 'dh'")
        parsed.append(
            DHLink(
                name=str(link.get("name", f"joint{i + 1}")),
                dh=_dh_row(link["dh"], f"{what}.dh"),
                body=read_body(link, what),
                **_link_limits(link.get("limits"), f"{what}.limits"),
            )
        )
    names = [link.name for link in parsed]
    if len(set(names)) != len(names):
        raise RobotDescriptionError(f"link names must be unique, got {names}")
    return tuple(parsed)


def _dh_row(table, what: str) -> DHRow:
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{what} must be a table with alpha, a, theta_offset, d")
    check_keys(table, ("alpha", "a", "theta_offset", "d"), what)
    try:
        values = {key: float(table[key]) for key in ("alpha", "a", "theta_offset", "d")}
    except KeyError as exc:
        raise RobotDescriptionError(f"{what}: missing key {exc}") from None
    except (TypeError, ValueError) as exc:
        raise RobotDescriptionError(f"{what}: {exc}") from None
    if not all(np.isfinite(list(values.values()))):
        raise RobotDescriptionError(f"{what}: values must be finite")
    return DHRow(**values)


def _link_limits(table, what: str) -> dict:
    """A DH link's optional ``limits`` table: position_lower/upper (rad), velocity (rad/s),
    acceleration (rad/s^2), torque (N m); an omitted key is no limit of that kind."""
    if table is None:
        return {}
    values = read_limit_values(table, what)
    lower, upper = values.get("position_lower", -math.inf), values.get("position_upper", math.inf)
    return {"position": (lower, upper), **{k: values[k] for k in ("velocity", "acceleration", "torque") if k in values}}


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
