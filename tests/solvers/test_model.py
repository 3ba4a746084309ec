"""Physics checks of the free-floating model and its generalized Jacobian (eqs. 2-4)."""

import numpy as np
import pinocchio as pin
import pytest

from solvers.model import FreeFloatingModel
from solvers.robot import paper_arm, robot_from_dict
from tests.conftest import PAPER_Q0, measured_end_effector_twist


def random_base(rng):
    quat = rng.normal(size=4)
    return rng.normal(size=3), quat / np.linalg.norm(quat)


def test_mass_matrix_symmetric_positive_definite(paper_model, rng):
    for _ in range(5):
        q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
        mass = paper_model.kinematics(q_full).mass_matrix
        assert np.allclose(mass, mass.T, atol=1e-9)
        assert np.linalg.eigvalsh(mass).min() > 0


def test_generalized_jacobian_matches_finite_difference_of_free_floating_motion(paper_model, rng):
    """Central difference of the EE pose along the momentum-conserving motion equals J* dq."""
    dt = 1e-4
    for _ in range(5):
        q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
        dq = rng.normal(size=7)
        predicted = paper_model.generalized_jacobian(q_full) @ dq
        measured = measured_end_effector_twist(paper_model, q_full, dq, dt)
        assert np.linalg.norm(measured - predicted) <= 1e-6 * np.linalg.norm(predicted)


def test_total_momentum_is_zero_along_resolved_motion(paper_model, rng):
    q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
    for _ in range(20):
        dq = rng.normal(size=7) * 0.05
        v = paper_model.full_velocity(q_full, dq)
        data = paper_model.model.createData()
        hg = pin.computeCentroidalMomentum(paper_model.model, data, q_full, v)
        assert np.linalg.norm(hg.linear) < 1e-6 and np.linalg.norm(hg.angular) < 1e-5
        q_full = pin.integrate(paper_model.model, q_full, v * 0.1)


def test_generalized_jacobian_differs_from_fixed_base_by_about_sixteen_percent(paper_model):
    kin = paper_model.kinematics(paper_model.configuration(PAPER_Q0))
    rel = np.linalg.norm(kin.generalized_jacobian - kin.fixed_base_jacobian) / np.linalg.norm(
        kin.fixed_base_jacobian
    )
    assert 0.12 < rel < 0.20


def test_paper_pose_and_target_distance(paper_model):
    """From theta_ini the paper's target is a 7.08 m move and a ~153 deg rotation."""
    kin = paper_model.kinematics(paper_model.configuration(PAPER_Q0))
    target_rotation = pin.rpy.rpyToMatrix(0.0, -0.5, -2.0)
    assert np.linalg.norm(np.array([9.5, 0.0, 3.0]) - kin.ee_position) == pytest.approx(7.08, abs=0.01)
    angle = np.linalg.norm(pin.log3(kin.ee_rotation.T @ target_rotation))
    assert np.rad2deg(angle) == pytest.approx(153.0, abs=1.0)


def test_modified_dh_keeps_seven_degrees_of_freedom(paper_model, rng):
    """Read as standard DH, joints 1 and 2 would be collinear and J would lose rank."""
    for _ in range(10):
        jac = paper_model.generalized_jacobian(paper_model.configuration(rng.uniform(-np.pi, np.pi, 7)))
        assert np.linalg.matrix_rank(jac, tol=1e-6) == 6
    axes = []
    data = paper_model.model.createData()
    pin.forwardKinematics(paper_model.model, data, paper_model.configuration(np.zeros(7)))
    for joint in (2, 3):
        axes.append(data.oMi[joint].rotation[:, 2])
    assert abs(abs(axes[0] @ axes[1]) - 1.0) > 1e-3, "joints 1 and 2 are collinear"


def test_inertial_parameters_from_table_2():
    robot = paper_arm()
    assert [link.body.mass for link in robot.links] == [30, 30, 70, 75, 30, 30, 40]
    link4 = np.asarray(robot.links[3].body.inertia)
    assert link4[0, 2] == link4[2, 0] == -4.0
    model = FreeFloatingModel(robot)
    assert model.dof == 7
    assert model.model.inertias[1].mass == 1e5


def test_other_dh_robot_is_accepted():
    data = {
        "name": "planar3",
        "base": {"mass": 100.0, "inertia": [[10, 0, 0], [0, 10, 0], [0, 0, 10]]},
        "links": [
            {"dh": {"alpha": 0, "a": a, "theta_offset": 0, "d": 0}, "mass": 1.0, "com": [0.5, 0, 0],
             "inertia": [[0.01, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}
            for a in (0.0, 1.0, 1.0)
        ],
    }
    model = FreeFloatingModel(robot_from_dict(data))
    assert model.dof == 3
    assert model.generalized_jacobian(model.configuration(np.array([0.1, 0.2, 0.3]))).shape == (6, 3)


def test_crba_fills_the_whole_symmetric_mass_matrix(paper_model, rng):
    """eq. 4 (solvers._native.generalized_jacobian) reads the base rows of M: they must not be left
    as an empty triangle."""
    q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
    mass = pin.crba(paper_model.model, paper_model.model.createData(), q_full)
    assert np.abs(mass[6:, :6]).max() > 1.0
    assert np.allclose(mass, mass.T, atol=1e-9 * np.abs(mass).max())


def test_generalized_jacobian_in_inertial_axes_rotates_with_the_base(paper_model, rng):
    """J*(q, base attitude R) = diag(R, R) J*(q, identity); the base position changes nothing."""
    q = rng.uniform(-np.pi, np.pi, 7)
    reference = paper_model.generalized_jacobian(paper_model.configuration(q))
    for _ in range(5):
        position, quat = random_base(rng)
        rotation = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()  # (w, x, y, z)
        jac = paper_model.generalized_jacobian(paper_model.configuration(q, position * 100, quat))
        assert np.allclose(jac[:3], rotation @ reference[:3], atol=1e-10)
        assert np.allclose(jac[3:], rotation @ reference[3:], atol=1e-10)
        assert np.linalg.norm(jac - reference) > 1e-3, "J* must depend on the base attitude"


def test_base_jacobian_conserves_linear_and_angular_momentum(paper_model, rng):
    """Each column of J_bm, with its unit joint rate, gives a motion of zero total momentum,
    computed body by body in the inertial frame (not from the mass-matrix rows used to build it)."""
    model = paper_model.model
    data = model.createData()
    q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
    base_jac = paper_model.kinematics(q_full).base_jacobian
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = 1.0
        v = np.concatenate([base_jac @ dq, dq])
        pin.forwardKinematics(model, data, q_full, v)
        linear, angular = np.zeros(3), np.zeros(3)
        for joint in range(1, model.njoints):
            placement, inertia = data.oMi[joint], model.inertias[joint]
            # body twist -> inertial frame; momentum of the body about the inertial origin
            momentum = placement.act(inertia * data.v[joint])
            linear += momentum.linear
            angular += momentum.angular
        scale = np.abs(base_jac[:, j]).max() * 1e5 + 1.0
        assert np.linalg.norm(linear) < 1e-9 * scale and np.linalg.norm(angular) < 1e-9 * scale * 10


def test_hot_path_matches_kinematics_and_is_c_contiguous(paper_model, rng):
    q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
    kin = paper_model.kinematics(q_full)
    jac = paper_model.generalized_jacobian(q_full)
    assert jac.flags["C_CONTIGUOUS"] and jac.shape == (6, 7)
    assert np.allclose(jac, kin.generalized_jacobian, atol=1e-13)
    assert np.allclose(kin.generalized_jacobian, kin.fixed_base_jacobian + _frame_jac(paper_model, q_full)[:, :6] @ kin.base_jacobian)
    assert np.allclose(paper_model.base_jacobian(q_full), kin.base_jacobian)
    assert np.allclose(paper_model.end_effector_pose(q_full).translation, kin.ee_position)


def _frame_jac(model, q_full):
    return pin.computeFrameJacobian(
        model.model, model.model.createData(), q_full, model.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )


def test_configuration_normalises_and_names_bad_arguments(paper_model):
    q_full = paper_model.configuration(np.zeros(7), [1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 2.0])
    assert np.allclose(q_full[:7], [1, 2, 3, 0, 0, 0, 1])
    alias = paper_model.configuration(np.zeros(7), base_orientation_xyzw=[0.0, 0.0, 2.0, 0.0])
    assert np.allclose(alias[3:7], [0, 0, 1, 0])
    with pytest.raises(ValueError, match="q must have 7"):
        paper_model.configuration(np.zeros(6))
    with pytest.raises(ValueError, match="base_position"):
        paper_model.configuration(np.zeros(7), [1.0, 2.0])
    for bad in ([0.0, 0.0, 0.0, 0.0], [np.nan, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0]):
        with pytest.raises(ValueError, match="base_orientation"):
            paper_model.configuration(np.zeros(7), None, bad)


def test_each_thread_gets_its_own_workspace(paper_model):
    import threading

    seen = []
    thread = threading.Thread(target=lambda: seen.append(paper_model.data))
    thread.start()
    thread.join()
    assert seen[0] is not paper_model.data
    assert paper_model.data is paper_model.data


def test_step_kinematics_predicts_the_free_floating_motion_and_outlives_the_next_call(paper_model, rng):
    """The simulation loop's lean variant: [J_bm dq; dq] has zero momentum, and moving along it
    changes the returned EE pose at the rate J* dq (central difference); the pose arrays of one
    call are not overwritten by the following calls."""
    model, dt = paper_model.model, 1e-4
    for _ in range(3):
        q_full = paper_model.configuration(rng.uniform(-np.pi, np.pi, 7), *random_base(rng))
        dq = rng.normal(size=7)
        position, rotation, jacobian, base_jacobian = paper_model.step_kinematics(q_full)
        v = np.concatenate([base_jacobian @ dq, dq])
        momentum = pin.computeCentroidalMomentum(model, model.createData(), q_full, v)
        assert np.linalg.norm(momentum.linear) < 1e-9 and np.linalg.norm(momentum.angular) < 1e-8
        (p_minus, r_minus, *_), (p_plus, r_plus, *_) = (
            paper_model.step_kinematics(pin.integrate(model, q_full, v * step)) for step in (-dt, dt)
        )
        measured = np.concatenate([p_plus - p_minus, pin.log3(r_plus @ r_minus.T)]) / (2 * dt)
        predicted = jacobian @ dq
        assert np.linalg.norm(measured - predicted) <= 1e-6 * np.linalg.norm(predicted)
        reference = paper_model.end_effector_pose(q_full)
        assert np.allclose(position, reference.translation, atol=1e-12)
        assert np.allclose(rotation, reference.rotation, atol=1e-12)
        assert jacobian.flags["C_CONTIGUOUS"] and jacobian.shape == base_jacobian.shape == (6, 7)
