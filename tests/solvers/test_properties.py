"""Property tests (hypothesis) over the resolvers and the kinematics at the edges of their inputs.

tests/solvers/resolvers/test_base.py already covers random states, huge twists and quaternions
of extreme scale; this file adds what it leaves out:

* joint rates *exactly* at 0, +-v_s, +-v_s (1 + margin) and one ulp either side of v_s (the
  pole of eq. 9 and the QP's sign choice), mixed per joint, near-singular states included;
* the documented residual bounds: ``ok`` means ||J* theta_dot - x_dot|| <= 1e-8 max(1, ||x_dot||);
  a damped pseudo-inverse never overshoots (||J J^+ x_dot - x_dot|| <= ||x_dot||, since J J^+ has
  eigenvalues sigma^2 / (sigma^2 + mu^2) in [0, 1]); a large residual is never reported ``ok``;
* the QP's ``ok`` really means floors met with zero slack;
* the whole path through the wire format: base attitudes anywhere on the unit sphere (and up to
  the 1e-3 norm tolerance off it), far base positions, multi-turn joint angles: the service's
  answer satisfies J* theta_dot = x_dot with J* computed here from the same state, and agrees with
  /v1/kinematics' own J*.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers.resolvers import Status, make_resolver, resolve
from solvers.resolvers.qp import QpParameters
from tests.conftest import SINGULAR_Q, VS, shared_paper_model

MARGIN = QpParameters().margin
SPECIAL_RATES = [0.0, VS, -VS, VS * (1 + MARGIN), -VS * (1 + MARGIN), math.nextafter(VS, 0.0),
                 math.nextafter(VS, 1.0), -math.nextafter(VS, 0.0), 3 * VS, -1e3]
RESOLVERS = ["pinv", "gpm", "qp"]


def _task_tolerance(twist) -> float:
    return 1e-8 * max(1.0, float(np.linalg.norm(twist)))


@settings(max_examples=120, deadline=None)
@given(
    rates=st.lists(st.sampled_from(SPECIAL_RATES), min_size=7, max_size=7),
    name=st.sampled_from(RESOLVERS),
    near_singular=st.sampled_from([None, 0.0, 1e-9, 1e-6, 1e-3]),
    seed=st.integers(0, 2**32 - 1),
    log_twist=st.floats(-300, 3),
)
def test_rates_exactly_at_the_band_edges_give_finite_honest_answers(rates, name, near_singular, seed, log_twist):
    model = shared_paper_model()
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, 7) if near_singular is None else SINGULAR_Q + rng.normal(size=7) * near_singular
    jacobian = model.generalized_jacobian(model.configuration(q))
    twist = rng.normal(size=6) * 10.0**log_twist
    result = resolve(make_resolver(name), jacobian, twist, np.array(rates), VS)
    d = result.diagnostics
    assert np.all(np.isfinite(result.dq)) and math.isfinite(d.task_residual)
    residual = float(np.linalg.norm(jacobian @ result.dq - twist))
    rounding = 1e-12 * max(1.0, float(np.linalg.norm(twist)), float(np.linalg.norm(result.dq)))
    assert residual == pytest.approx(d.task_residual, rel=1e-6, abs=rounding)
    if residual > _task_tolerance(twist):
        assert result.status is not Status.OK and d.notes, (residual, result.status)
    if result.status is Status.OK:
        assert d.damping == 0.0 and not d.notes
    if name == "pinv" and d.damping > 0.0:  # damped least squares never overshoots the task
        assert residual <= float(np.linalg.norm(twist)) * (1 + 1e-9)
    if name == "qp" and result.status is Status.OK:
        assert result.details.stage == "hard" and not any(result.details.slack)
        assert np.all(np.abs(result.dq) >= VS * (1 + MARGIN) * (1 - 1e-6))
        assert set(result.details.signs) <= {-1, 1}


@settings(max_examples=60, deadline=None)
@given(rates=st.lists(st.sampled_from(SPECIAL_RATES), min_size=7, max_size=7), seed=st.integers(0, 2**32 - 1))
def test_gpm_step_stays_on_the_task_at_the_pole(rates, seed):
    """At |theta_dot_i| = v_s exactly H's pole is guarded: the step is finite and only moves in ker J*."""
    model = shared_paper_model()
    rng = np.random.default_rng(seed)
    jacobian = model.generalized_jacobian(model.configuration(rng.uniform(-np.pi, np.pi, 7)))
    twist = rng.normal(size=6) * 0.01
    gpm = resolve(make_resolver("gpm"), jacobian, twist, np.array(rates), VS)
    pinv = resolve(make_resolver("pinv"), jacobian, twist, np.array(rates), VS)
    assert all(math.isfinite(v) for v in dataclasses.astuple(gpm.details) if isinstance(v, float)), gpm.details
    step = gpm.dq - pinv.dq
    assert np.linalg.norm(jacobian @ step) <= 1e-9 * max(1.0, np.linalg.norm(step))


# -- through the wire format --------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    from fastapi.testclient import TestClient

    from service.app import create_app

    with TestClient(create_app(), raise_server_exceptions=False) as test_client:
        yield test_client


def _quaternion(data, off_unit: float) -> list[float]:
    raw = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    if np.linalg.norm(raw) < 1e-3:
        raw = np.array([0.0, 0.0, 0.0, 1.0])
    return (raw / np.linalg.norm(raw) * (1.0 + off_unit)).tolist()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    data=st.data(),
    name=st.sampled_from(RESOLVERS),
    off_unit=st.sampled_from([0.0, 9.9e-4, -9.9e-4, 1e-12]),
    position_scale=st.sampled_from([0.0, 1.0, 1e6]),
    angle_turns=st.sampled_from([1, 10, 150]),
    twist_scale=st.sampled_from([1e-12, 1e-3, 1.0, 1e3]),
)
def test_any_valid_state_on_the_wire_is_answered_on_task(client, data, name, off_unit, position_scale, angle_turns,
                                                           twist_scale):
    model = shared_paper_model()
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    orientation = _quaternion(data, off_unit)
    position = (rng.uniform(-1, 1, 3) * position_scale).tolist()
    q = rng.uniform(-2 * np.pi * angle_turns, 2 * np.pi * angle_turns, 7).tolist()
    body = {
        "resolver": name, "q": q, "dq": data.draw(st.lists(st.sampled_from(SPECIAL_RATES), min_size=7, max_size=7)),
        "twist": (rng.uniform(-1, 1, 6) * twist_scale).tolist(),
        "base": {"position": position, "orientation": orientation},
    }
    response = client.post("/v1/resolve", json=body)
    assert response.status_code == 200, response.text
    answer = response.json()
    dq = np.array(answer["dq"])
    assert np.all(np.isfinite(dq))
    unit = np.array(orientation) / np.linalg.norm(orientation)
    jacobian = model.generalized_jacobian(model.configuration(np.array(q), np.array(position), unit))
    residual = float(np.linalg.norm(jacobian @ dq - np.array(body["twist"])))
    rounding = 1e-12 * max(1.0, float(np.linalg.norm(body["twist"])), float(np.linalg.norm(dq)))
    assert residual == pytest.approx(answer["diagnostics"]["task_residual"], rel=1e-6, abs=rounding)
    if answer["status"] == "ok":
        assert residual <= _task_tolerance(body["twist"])
    else:
        assert answer["diagnostics"]["notes"]
    kinematics = client.post("/v1/kinematics", json={"q": q, "base": body["base"]})
    assert kinematics.status_code == 200
    np.testing.assert_allclose(np.array(kinematics.json()["generalized_jacobian"]), jacobian, atol=1e-9)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    weights=st.fixed_dictionaries({
        "slack_linear_weight": st.sampled_from([1.0, 1e3, 1e9]),
        "task_slack_weight": st.sampled_from([1.0, 1e4, 1e9]),
        "continuity_weight": st.sampled_from([0.0, 1.0, 1e9]),
    }),
    backend=st.sampled_from(["nullspace", "daqp", "proxsuite", "osqp"]),
    singular=st.booleans(),
    twist_scale=st.sampled_from([1e-12, 1e-2, 1.0, 1e3]),
    rate_scale=st.sampled_from([0.0, 1e-2, 1e3]),
)
def test_qp_answers_without_the_pinv_fallback_up_to_the_wire_weight_limit(seed, weights, backend, singular, twist_scale,
                                                                          rate_scale):
    """Up to QP_WEIGHT_LIMIT every backend's answer verifies, at any state drawn here; beyond it (at
    1e12) some states have no verified answer, which is why the wire bounds the weights there."""
    from solvers.parameters import AdvancedQp
    from solvers.parameters.qp import QP_WEIGHT_LIMIT

    assert max(weights.values()) <= QP_WEIGHT_LIMIT
    model = shared_paper_model()
    rng = np.random.default_rng(seed)
    q = SINGULAR_Q if singular else rng.uniform(-np.pi, np.pi, 7)
    jacobian = model.generalized_jacobian(model.configuration(q))
    advanced = AdvancedQp(slack_linear_weight=weights["slack_linear_weight"],
                          slack_quadratic_weight=weights["slack_linear_weight"],
                          task_slack_weight=weights["task_slack_weight"])
    parameters = QpParameters(backend=backend, continuity_weight=weights["continuity_weight"], advanced=advanced)
    result = resolve(make_resolver("qp", parameters), jacobian, rng.normal(size=6) * twist_scale,
                     rng.normal(size=7) * rate_scale, VS)
    assert result.details.backend != "pinv", result.diagnostics.notes
    assert result.details.verified is True
