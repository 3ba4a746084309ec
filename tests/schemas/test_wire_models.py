"""The wire models on their own: bounds, unit quaternions, robot-dependent lengths, parameter
blocks that mirror the solver dataclasses."""

import dataclasses
import math

import pytest
from pydantic import ValidationError

from schemas import catalog
from schemas.common import BasePose
from schemas.resolve import ResolveRequest
from schemas.resolvers import GpmParams, QpParams, ResolverChoice
from schemas.simulation import CompareRequest, SimulateRequest
from solvers.resolvers.gpm import GpmParameters
from solvers.resolvers.qp.parameters import QpParameters

BODY = {"resolver": "pinv", "q": [0.0] * 7, "dq": [0.0] * 7, "twist": [0.0] * 6}


def _fields(error: ValidationError) -> list[tuple]:
    return [e["loc"] for e in error.errors()]


def test_quaternion_is_normalised_and_checked():
    pose = BasePose(orientation=[0.0, 0.0, 0.7071, 0.7071])
    assert math.isclose(sum(v * v for v in pose.orientation), 1.0)
    for bad in ([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.5, 0.5], [1.0, 1.0, 0.0, 0.0]):
        with pytest.raises(ValidationError) as error:
            BasePose(orientation=bad)
        assert _fields(error.value)[0][0] == "orientation"


def test_joint_vectors_follow_the_robot():
    catalog.register_robot("test_three_joint", 3)
    ResolveRequest.model_validate({**BODY, "robot": "test_three_joint", "q": [0.0] * 3, "dq": [0.0] * 3})
    with pytest.raises(ValidationError) as error:
        ResolveRequest.model_validate({**BODY, "robot": "test_three_joint"})
    assert {loc for loc in _fields(error.value)} == {("q",), ("dq",)}


def test_unknown_robot_is_reported_once_not_as_length_errors():
    with pytest.raises(ValidationError) as error:
        ResolveRequest.model_validate({**BODY, "robot": "nope"})
    assert _fields(error.value) == [("robot",)]


def test_invalid_robot_does_not_check_joint_lengths_against_the_default_robot():
    # Review finding 5: q/dq of a 3-joint robot misspelled were checked against paper_arm's 7 joints.
    short = {**BODY, "q": [0.0] * 3, "dq": [0.0] * 3}
    for robot in ("test_thre_joint", 5):
        with pytest.raises(ValidationError) as error:
            ResolveRequest.model_validate({**short, "robot": robot})
        assert _fields(error.value) == [("robot",)]
    with pytest.raises(ValidationError) as error:  # an omitted robot is the default one, and is checked
        ResolveRequest.model_validate(short)
    assert _fields(error.value) == [("q",), ("dq",)]
    with pytest.raises(ValidationError) as error:
        SimulateRequest.model_validate({"resolver": "pinv", "robot": "nope", "q0": [0.0] * 3})
    assert _fields(error.value) == [("robot",)]


def test_qp_signs_are_documented_as_the_two_directions_emitted():
    # The floor |theta_dot_i| >= v_s picks a side per joint; 0 is never emitted (finding 9).
    from schemas.resolve import QpDetails

    description = QpDetails.model_fields["signs"].description
    assert "-1 or +1" in description and "0" not in description


def test_strings_and_booleans_are_not_numbers():
    for bad in ("0.1", True):
        with pytest.raises(ValidationError):
            ResolveRequest.model_validate_json(
                '{"resolver": "pinv", "q": [%s, 0, 0, 0, 0, 0, 0], "dq": [0,0,0,0,0,0,0], "twist": [0,0,0,0,0,0]}'
                % ('"0.1"' if bad == "0.1" else "true"))


def test_parameter_blocks_mirror_the_solver_dataclasses():
    assert {f.name for f in dataclasses.fields(GpmParameters)} == set(GpmParams.model_fields)
    assert {f.name for f in dataclasses.fields(QpParameters)} == set(QpParams.model_fields)
    assert GpmParams().model_dump() == dataclasses.asdict(GpmParameters())
    defaults = dataclasses.asdict(QpParameters())
    assert QpParams().model_dump() == defaults


def test_block_must_match_the_resolver():
    ResolverChoice(resolver="gpm", gpm={"lambda": -2.0})
    with pytest.raises(ValidationError) as error:
        ResolverChoice(resolver="pinv", gpm={"lambda": -2.0})
    assert _fields(error.value) == [("gpm",)]
    assert GpmParams.model_validate({"lambda": -2.0}).lambda_ == -2.0


def test_qp_backend_choices_come_from_the_solver():
    from solvers.resolvers.qp.parameters import BACKEND_NAMES

    schema = QpParams.model_json_schema()
    assert tuple(schema["properties"]["backend"]["enum"]) == BACKEND_NAMES


def test_simulation_requests_bound_their_size():
    SimulateRequest(resolver="pinv", duration=10.0, control_period=0.01)
    with pytest.raises(ValidationError):
        SimulateRequest(resolver="pinv", control_period=1e-6)
    with pytest.raises(ValidationError):
        CompareRequest(resolvers=[{"resolver": "pinv"}] * 9)
