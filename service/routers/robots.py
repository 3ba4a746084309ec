"""GET /v1/robots, /v1/robots/{name}."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.robots import RobotInfo, RobotList
from solvers.model import FreeFloatingModel

from ..joint_limits import limits_to_wire
from ..problems import problem_responses
from ..responses import json_response

router = APIRouter(prefix="/v1/robots", tags=["robots"], responses=problem_responses(401))


def robot_info(model: FreeFloatingModel) -> dict:
    robot = model.robot
    return {
        "name": robot.name,
        "description": robot.description,
        "dof": model.dof,
        "source": robot.source,
        "joint_names": list(model.joint_names),
        "joint_types": list(robot.joint_types),
        "stribeck_velocity": list(robot.stribeck_velocity) if isinstance(robot.stribeck_velocity, tuple)
        else robot.stribeck_velocity,
        "end_effector": robot.end_effector,
        "dh": [
            {"alpha": l.dh.alpha, "a": l.dh.a, "theta_offset": l.dh.theta_offset, "d": l.dh.d} for l in robot.links
        ] if robot.source == "dh" else None,
        # The file name only: server paths stay private.
        "urdf": Path(robot.urdf_path).name if robot.urdf_path else None,
        "limits": limits_to_wire(model.limits),
    }


@router.get("", response_model=RobotList, summary="Robot models this server has loaded")
async def list_robots(request: Request) -> Response:
    registry = request.app.state.robots
    return json_response({
        "default": registry.default,
        "robots": [robot_info(registry.models[name]) for name in registry.names()],
    })


@router.get("/{name}", response_model=RobotInfo, summary="One robot model", responses=problem_responses(404))
async def get_robot(name: str, request: Request) -> Response:
    return json_response(robot_info(request.app.state.robots.get(name)))
