"""Which robots exist and how many joints each has, for validating vector lengths.

The request models check that ``q``, ``dq``, ... have one entry per joint of the chosen robot. The
schemas cannot build Pinocchio models, so they read the joint count from this small table: it is
filled from the built-in DH descriptions on first use and extended by the service with every robot
it loaded at start-up (:func:`register_robot`), URDF robots included.
"""

from __future__ import annotations

import threading

from solvers.robot import DEFAULT_ROBOT, builtin_robots

_lock = threading.Lock()
_dofs: dict[str, int] = {}

#: Longest joint vector any request may carry, whatever the robot (bounds the work per request).
MAX_DOF = 64


def _ensure_builtins() -> None:
    if _dofs:
        return
    with _lock:
        if not _dofs:
            for name, robot in builtin_robots().items():
                if robot.source == "dh":
                    _dofs[name] = len(robot.links)


def register_robot(name: str, dof: int) -> None:
    """Make ``name`` a valid ``robot`` value whose joint vectors have ``dof`` entries."""
    _ensure_builtins()
    with _lock:
        _dofs[name] = int(dof)


def robot_dof(name: str) -> int | None:
    """Joint count of robot ``name``, or None when no such robot is known."""
    _ensure_builtins()
    return _dofs.get(name)


def robot_names() -> tuple[str, ...]:
    _ensure_builtins()
    return tuple(sorted(_dofs))


__all__ = ["DEFAULT_ROBOT", "MAX_DOF", "register_robot", "robot_dof", "robot_names"]
