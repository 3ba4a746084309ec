"""Which robots exist and how many joints each has, for validating vector lengths.

The request models check that ``q``, ``dq``, ... have one entry per joint of the chosen robot. The
schemas cannot build Pinocchio models, so they read the joint count from this small table: it is
filled from the built-in descriptions on first use and extended by the service with every robot
it loaded at start-up (:func:`register_robot`), URDF robots included.
"""

from __future__ import annotations

import threading

#: The robot a request names by default (:data:`solvers.robot.DEFAULT_ROBOT`; a test checks it).
DEFAULT_ROBOT = "paper_arm"

_lock = threading.Lock()
_dofs: dict[str, int] = {}
#: True where the solvers are not installed (a client-only use of :mod:`stribeck_client`): no robot
#: is known here, so any robot name passes and vector lengths are left to the server.
_open = False


def _builtin_robots():
    """``solvers.robot.builtin_robots``, imported on first use (importing the schemas pulls in no
    numerics), or None without the solvers."""
    try:
        from solvers.robot import builtin_robots
    except ImportError:
        return None
    return builtin_robots

#: Longest joint vector any request may carry, whatever the robot (bounds the work per request).
MAX_DOF = 64


def _ensure_builtins() -> None:
    global _open
    if _dofs or _open:
        return
    builtin_robots = _builtin_robots()
    if builtin_robots is None:
        _open = True
        return
    with _lock:
        if not _dofs:
            for name, robot in builtin_robots().items():
                _dofs[name] = robot.dof


def register_robot(name: str, dof: int) -> None:
    """Make ``name`` a valid ``robot`` value whose joint vectors have ``dof`` entries."""
    _ensure_builtins()
    with _lock:
        _dofs[name] = int(dof)


def robot_dof(name: str) -> int | None:
    """Joint count of robot ``name``, or None when no such robot is known."""
    _ensure_builtins()
    return _dofs.get(name)


def is_open() -> bool:
    """True when no robot is known here (no solvers installed): any name is accepted."""
    _ensure_builtins()
    return _open and not _dofs


def robot_names() -> tuple[str, ...]:
    _ensure_builtins()
    return tuple(sorted(_dofs))


__all__ = ["DEFAULT_ROBOT", "MAX_DOF", "is_open", "register_robot", "robot_dof", "robot_names"]
