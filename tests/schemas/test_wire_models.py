"""The wire models on their own: bounds, unit quaternions, robot-dependent lengths, parameter
blocks and details that mirror the solver dataclasses, the resolver union."""

import dataclasses
import math

import pytest
from pydantic import TypeAdapter, ValidationError

from schemas import catalog
from schemas.common import BasePose
from schemas.resolve import ResolveRequest, ResolverChoice
from schemas.resolvers import GpmParams, QpParams, client_errors, wire_model, wire_resolvers
from schemas.simulation import CompareRequest, SimulateRequest
from solvers.parameters import (AdvancedQp, GpmParameters, ParameterError, PreviewSettings, QpParameters, resolver_names,
                                resolver_spec)
from solvers.parameters.fields import build, declared
from solvers.parameters.qp import QP_BACKENDS, SIGN_POLICIES
from solvers.resolvers.qp import BACKEND_NAMES

BODY = {"resolver": "pinv", "q": [0.0] * 7, "dq": [0.0] * 7, "twist": [0.0] * 6}


def _fields(error: ValidationError, root_is_choice: bool = True) -> list[tuple]:
    """Error locations as a client sees them (the union's tag dropped)."""
    return [e["loc"] for e in client_errors(error.errors(), root_is_choice)]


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
    # An unknown robot's joint count is unknown: q and dq are not checked against the default
    # robot's 7 joints (which would add two misleading errors to the one that names ``robot``).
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
    # The floor |theta_dot_i| >= v_s picks a side per joint, so a sign is -1 or +1, never 0.
    from schemas.resolvers import QpDetails

    description = QpDetails.model_fields["signs"].description
    assert "-1 or +1" in description and "0" not in description


def test_strings_and_booleans_are_not_numbers():
    for bad in ("0.1", True):
        with pytest.raises(ValidationError):
            ResolveRequest.model_validate_json(
                '{"resolver": "pinv", "q": [%s, 0, 0, 0, 0, 0, 0], "dq": [0,0,0,0,0,0,0], "twist": [0,0,0,0,0,0]}'
                % ('"0.1"' if bad == "0.1" else "true"))


def _wire_fields(cls) -> set[str]:
    return {f.name for f, spec, _ in declared(cls) if spec.wire}


def _wire_defaults(instance) -> dict:
    """The dataclass's values as the wire holds them: wire fields only, tuples as lists."""
    values = {}
    for f, spec, _ in declared(type(instance)):
        value = getattr(instance, f.name)
        if not spec.wire:
            continue
        if dataclasses.is_dataclass(value):
            value = _wire_defaults(value)
        values[f.name] = list(value) if isinstance(value, tuple) else value
    return values


def test_every_wire_block_is_derived_from_its_dataclass():
    """One definition: the wire block has the dataclass's wire fields, defaults and descriptions."""
    assert tuple(wire_resolvers()) == resolver_names()
    for name, wire in wire_resolvers().items():
        spec = resolver_spec(name)
        if wire.parameters is None:
            assert not _wire_fields(spec.parameters), name
        else:
            assert set(wire.parameters.model_fields) == _wire_fields(spec.parameters), name
            assert wire.parameters().model_dump() == _wire_defaults(spec.parameters()), name
            assert build(spec.parameters, wire.parameters().model_dump()) == spec.parameters(), name
            for f, declared_spec, _ in declared(spec.parameters):
                if declared_spec.wire:
                    assert wire.parameters.model_fields[f.name].description == declared_spec.description
        if wire.details is None:
            assert spec.details is None, name
        else:
            assert set(wire.details.model_fields) == {f.name for f in dataclasses.fields(spec.details)}, name


def _just_outside(spec) -> list[float]:
    """A value just past each bound a field declares (an open bound's own value is past it)."""
    values = []
    if spec.ge is not None:
        values.append(spec.ge - 1e-9 * max(1.0, abs(spec.ge)))
    if spec.le is not None:
        values.append(spec.le + 1e-9 * max(1.0, abs(spec.le)))
    values += [bound for bound in (spec.gt, spec.lt) if bound is not None]
    return values


@pytest.mark.parametrize("cls", [GpmParameters, QpParameters, PreviewSettings, AdvancedQp])
def test_the_wire_and_the_dataclass_refuse_the_same_values(cls):
    """Every bound is one declaration: just past it the dataclass raises ParameterError naming the
    field, and the wire block a ValidationError at the same field."""
    model = wire_model(cls)
    checked = 0
    for f, spec, _ in declared(cls):
        for bad in _just_outside(spec) if spec.wire else ():
            with pytest.raises(ParameterError) as refused:
                cls(**{f.name: bad})
            assert refused.value.field == f.name
            with pytest.raises(ValidationError) as invalid:
                model.model_validate({spec.alias or f.name: bad})
            assert invalid.value.errors()[0]["loc"] == (spec.alias or f.name,)
            checked += 1
    assert checked >= 2


def test_a_nested_block_names_its_field_from_the_top():
    with pytest.raises(ParameterError) as refused:
        build(QpParameters, {"preview": {"horizon": 0.05, "step": 0.1}})
    assert refused.value.field == "preview.horizon"
    with pytest.raises(ValidationError) as invalid:
        QpParams.model_validate({"preview": {"step": 0.001}})
    assert invalid.value.errors()[0]["loc"] == ("preview", "step")


def test_parameter_blocks_take_the_wire_names():
    assert GpmParams.model_validate({"lambda": -2.0}).lambda_ == -2.0
    assert build(GpmParameters, GpmParams.model_validate({"lambda": -2.0}).model_dump()).lambda_ == -2.0
    assert len(QpParams.model_fields) <= 10  # the qp block a user needs


def test_block_must_match_the_resolver():
    choice = TypeAdapter(ResolverChoice)
    assert choice.validate_python({"resolver": "gpm", "gpm": {"lambda": -2.0}}).gpm.lambda_ == -2.0
    with pytest.raises(ValidationError) as error:
        choice.validate_python({"resolver": "pinv", "gpm": {"lambda": -2.0}})
    (located,) = client_errors(error.value.errors(), root_is_choice=True)
    assert located["loc"] == ("gpm",) and "resolver is 'pinv'" in located["msg"]


def test_missing_or_unknown_resolver_is_reported_at_the_field():
    for body, kind in (({}, "missing"), ({"resolver": "newton"}, "literal_error"), ({"resolver": 7}, "literal_error")):
        with pytest.raises(ValidationError) as error:
            ResolveRequest.model_validate({**BODY, **body} if body else {k: v for k, v in BODY.items() if k != "resolver"})
        (located,) = client_errors(error.value.errors(), root_is_choice=True)
        assert located["loc"] == ("resolver",) and located["type"] == kind
    with pytest.raises(ValidationError) as error:
        CompareRequest.model_validate({"resolvers": [{"resolver": "pinv"}, {"resolver": "x"}], "gpm": {}})
    assert sorted(_fields(error.value, root_is_choice=False)) == [("gpm",), ("resolvers", 1, "resolver")]


def test_the_openapi_schema_shows_the_discriminator():
    schema = ResolveRequest.model_json_schema()
    assert schema["discriminator"]["propertyName"] == "resolver"
    assert set(schema["discriminator"]["mapping"]) == set(resolver_names())
    assert len(schema["oneOf"]) == len(resolver_names())


def test_qp_backend_and_sign_policy_choices_are_the_solvers():
    schema = QpParams.model_json_schema()
    assert tuple(schema["properties"]["backend"]["enum"]) == QP_BACKENDS == BACKEND_NAMES
    assert tuple(schema["properties"]["sign_policy"]["enum"]) == SIGN_POLICIES


def test_the_paper_defaults_shown_are_the_scenarios():
    from schemas.simulation import _PAPER
    from solvers.simulation import Scenario

    paper = Scenario()
    assert (_PAPER.duration, _PAPER.control_period, _PAPER.window, _PAPER.target_pose, _PAPER.friction_mode) == (
        paper.duration, paper.control_period, paper.window, paper.target_pose, paper.friction.mode)


def test_simulation_requests_bound_their_size():
    SimulateRequest.model_validate({"resolver": "pinv", "duration": 10.0, "control_period": 0.01})
    with pytest.raises(ValidationError):
        SimulateRequest.model_validate({"resolver": "pinv", "control_period": 1e-6})
    with pytest.raises(ValidationError):
        CompareRequest(resolvers=[{"resolver": "pinv"}] * 9)


def test_every_note_code_a_resolver_emits_is_defined_and_documented():
    """Notes are branched on by clients: each code in the solvers' source is in NOTE_CODES, the wire's
    enum, and docs/api.md's table."""
    import re
    from pathlib import Path

    from schemas.resolve import ResolveNote
    from solvers.parameters.notes import NOTE_CODES

    root = Path(__file__).resolve().parents[2]
    emitted = {code for path in (root / "solvers").rglob("*.py")
               for code in re.findall(r'Note\(\s*"(\w+)"', path.read_text())}
    emitted |= {code for path in (root / "solvers").rglob("*.py")
                for code in re.findall(r'Note\("(\w+)" if', path.read_text())}
    assert emitted and emitted <= set(NOTE_CODES), emitted - set(NOTE_CODES)
    assert set(ResolveNote.model_json_schema()["properties"]["code"]["enum"]) == set(NOTE_CODES)
    api = (root / "docs" / "api.md").read_text()
    assert [code for code in NOTE_CODES if f"`{code}`" not in api] == []
