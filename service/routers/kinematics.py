"""POST /v1/kinematics: pose and Jacobians (paper eqs. 2-4) at one state."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.responses import Response

from schemas.kinematics import KinematicsRequest, KinematicsResponse

from ..body import json_body, parse_body
from ..problems import problem_responses
from ..responses import json_response
from ..translate import kinematics_to_wire

router = APIRouter(prefix="/v1", tags=["kinematics"], responses=problem_responses(400, 401, 413, 415, 422))


@router.post("/kinematics", response_model=KinematicsResponse,
             summary="End-effector pose, J*, J_m and J_bm at one state", openapi_extra=json_body(KinematicsRequest))
async def kinematics(request: Request) -> Response:
    body = await parse_body(request, KinematicsRequest)
    model = request.app.state.robots.get(body.robot)
    return json_response(kinematics_to_wire(model, body))
