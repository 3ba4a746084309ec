"""The robot models the service serves, each built into Pinocchio once at start-up and reused.

:class:`FreeFloatingModel` keeps one Pinocchio ``Data`` per thread, so the models are shared by the
event loop and the job threads without rebuilding anything per request.
"""

from __future__ import annotations

from pathlib import Path

from schemas import catalog
from solvers.model import FreeFloatingModel
from solvers.robot import RobotDescription, RobotDescriptionError, builtin_robots, load_robot

from .problems import ServiceError


def _check_defaults(robot: RobotDescription, file_name: str) -> None:
    """A robot file's ``[defaults]`` are checked at start-up, not at its first simulate request."""
    if not robot.defaults:
        return
    from solvers.simulation.scenario import Scenario, ScenarioError  # the simulator's scenario rules

    try:
        Scenario.check_robot_defaults(robot)
    except ScenarioError as exc:
        raise RobotDescriptionError(f"{file_name}: {exc}") from None


def load_robot_file(path: str | Path) -> RobotDescription:
    """One extra robot file, read and checked (its ``[defaults]`` too). Raises
    :class:`RobotDescriptionError` with a message that starts with the file's name and names the key."""
    robot = load_robot(Path(path))
    _check_defaults(robot, Path(path).name)
    return robot


def robot_file_problem(paths: list[str] | tuple[str, ...]) -> str | None:
    """The first bad robot file's error as one line, or None when every file loads: what ``stribeck
    serve`` prints before starting (the app would raise the same error with a traceback)."""
    for path in paths:
        try:
            load_robot_file(path)
        except RobotDescriptionError as exc:
            return " ".join(str(exc).split())
    return None


class RobotRegistry:
    def __init__(self, default: str, extra_files: list[str] | tuple[str, ...] = ()):
        descriptions: dict[str, RobotDescription] = dict(builtin_robots())
        for path in extra_files:
            robot = load_robot_file(path)
            descriptions[robot.name] = robot
        if default not in descriptions:
            raise ValueError(f"default robot {default!r} is not among {sorted(descriptions)}")
        self.default = default
        self.models: dict[str, FreeFloatingModel] = {
            name: FreeFloatingModel(description) for name, description in descriptions.items()
        }
        for name, model in self.models.items():
            catalog.register_robot(name, model.dof)

    def get(self, name: str) -> FreeFloatingModel:
        try:
            return self.models[name]
        except KeyError:
            raise ServiceError(404, f"unknown robot {name!r}; available: {', '.join(sorted(self.models))}",
                               field="robot", code="unknown_robot") from None

    def names(self) -> list[str]:
        return sorted(self.models)
