"""POST /v1/kinematics checked against finite differences of the forward kinematics and against
momentum conservation (paper eqs. 2-4)."""

import numpy as np
import pytest
import pinocchio as pin

from schemas.kinematics import KinematicsResponse
from tests.conftest import PAPER_Q0
from tests.service.physics import ee_pose, ee_twist_by_finite_difference, total_momentum

BASE = {"position": [0.3, -0.2, 1.0], "orientation": [0.0, 0.0, np.sin(0.4), np.cos(0.4)]}


def _post(client, **body):
    response = client.post("/v1/kinematics", json={"q": PAPER_Q0.tolist(), **body})
    assert response.status_code == 200, response.text
    return KinematicsResponse.model_validate(response.json())


def test_pose_matches_forward_kinematics(client, paper_model):
    data = _post(client, base=BASE)
    q_full = paper_model.configuration(PAPER_Q0, BASE["position"], BASE["orientation"])
    pose = ee_pose(paper_model, q_full)
    np.testing.assert_allclose(data.end_effector.position, pose.translation, atol=1e-12)
    quaternion = np.asarray(data.end_effector.orientation)
    assert abs(np.linalg.norm(quaternion) - 1.0) < 1e-12
    rotation = pin.Quaternion(quaternion[3], *quaternion[:3]).toRotationMatrix()
    np.testing.assert_allclose(rotation, pose.rotation, atol=1e-12)


def test_fixed_base_jacobian_is_the_finite_difference_with_the_base_held(client, paper_model):
    data = _post(client, base=BASE)
    q_full = paper_model.configuration(PAPER_Q0, BASE["position"], BASE["orientation"])
    jacobian = np.asarray(data.fixed_base_jacobian)
    assert jacobian.shape == (6, 7)
    for i in range(7):
        v = np.zeros(paper_model.model.nv)
        v[6 + i] = 1.0
        np.testing.assert_allclose(jacobian[:, i], ee_twist_by_finite_difference(paper_model, q_full, v), atol=1e-6)


def test_generalized_jacobian_moves_the_base_with_zero_momentum(client, paper_model):
    data = _post(client, base=BASE)
    q_full = paper_model.configuration(PAPER_Q0, BASE["position"], BASE["orientation"])
    generalized = np.asarray(data.generalized_jacobian)
    base_jacobian = np.asarray(data.base_jacobian)
    assert data.base_jacobian_frame == "base"
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 1.0
        v = np.concatenate([base_jacobian @ dq, dq])  # base twist in the base frame, as Pinocchio's free-flyer
        np.testing.assert_allclose(total_momentum(paper_model, q_full, v), 0.0, atol=1e-8)
        np.testing.assert_allclose(generalized[:, i], ee_twist_by_finite_difference(paper_model, q_full, v), atol=1e-6)


def test_singular_values_summaries(client):
    data = _post(client)
    singular_values = np.linalg.svd(np.asarray(data.generalized_jacobian), compute_uv=False)
    assert data.sigma_min == pytest.approx(singular_values[-1], rel=1e-12)
    jacobian = np.asarray(data.generalized_jacobian)
    np.testing.assert_allclose(data.manipulability, np.sqrt(np.linalg.det(jacobian @ jacobian.T)), rtol=1e-9)
