"""Joint torques from the free-floating dynamics (eq. 7): base rows vanish, ABA gives the motion back."""

import numpy as np
import pinocchio as pin
import pytest

from solvers.simulation.dynamics import orbital_dynamics


def random_states(model, rng, count):
    q_full = np.array([model.configuration(rng.uniform(-np.pi, np.pi, 7), rng.normal(size=3), rng.normal(size=4))
                       for _ in range(count)])
    dq = 0.05 * rng.normal(size=(count, 7))
    v_full = np.array([model.full_velocity(q, d) for q, d in zip(q_full, dq)])
    ddq = 0.02 * rng.normal(size=(count, 7))
    friction = rng.uniform(-1.5, 1.5, size=(count, 7))
    return q_full, v_full, ddq, friction


def test_base_rows_of_the_dynamics_vanish(paper_model, rng):
    """M [a_b; theta_ddot] + c = [0; tau - T_f]: the unactuated base gets no generalized force."""
    dynamics = orbital_dynamics(paper_model)
    q_full, v_full, ddq, friction = random_states(paper_model, rng, 3000)  # > one CHUNK
    tau, base_acc = dynamics.joint_torques(q_full, v_full, ddq, friction)
    for k in range(0, 3000, 97):
        forces = dynamics.generalized_forces(q_full[k], v_full[k], np.concatenate([base_acc[k], ddq[k]]))
        scale = np.abs(forces[6:]).max() + 1.0
        assert np.abs(forces[:6]).max() < 1e-10 * scale  # seen: ~5e-13 N, N m
        assert np.allclose(forces[6:], tau[k] - friction[k], atol=1e-9 * scale)


def test_forward_dynamics_of_the_torques_reproduces_the_motion(paper_model, rng):
    """ABA (a different algorithm) with tau - T_f on the joints and no base wrench gives theta_ddot back."""
    dynamics = orbital_dynamics(paper_model)
    q_full, v_full, ddq, friction = random_states(paper_model, rng, 20)
    tau, base_acc = dynamics.joint_torques(q_full, v_full, ddq, friction)
    data = dynamics.model.createData()
    for k in range(20):
        drive = np.concatenate([np.zeros(6), tau[k] - friction[k]])
        acc = pin.aba(dynamics.model, data, q_full[k], v_full[k], drive)
        assert np.allclose(acc[6:], ddq[k], atol=1e-8)
        assert np.allclose(acc[:6], base_acc[k], atol=1e-10)


def test_no_gravity_in_orbit_and_shared_model_untouched(paper_model, rng):
    """At rest with no acceleration the drives only hold friction; the shared model keeps its gravity."""
    gravity_before = paper_model.model.gravity.linear.copy()
    dynamics = orbital_dynamics(paper_model)
    q_full = np.array([paper_model.configuration(rng.uniform(-3, 3, 7))])
    friction = np.full((1, 7), 0.7)
    tau, base_acc = dynamics.joint_torques(q_full, np.zeros((1, 13)), np.zeros((1, 7)), friction)
    assert np.allclose(tau, friction, atol=1e-12) and np.allclose(base_acc, 0.0, atol=1e-12)
    assert np.array_equal(paper_model.model.gravity.linear, gravity_before)
    assert orbital_dynamics(paper_model) is dynamics  # built once per model, then reused


def test_reaction_accelerates_the_base_against_the_arm(paper_model):
    """Accelerating joint 1 alone spins the base the other way (angular momentum balance)."""
    dynamics = orbital_dynamics(paper_model)
    q_full = paper_model.configuration(np.deg2rad([-50, -170, 150, -60, 130, 170, 0]))
    ddq = np.zeros((1, 7))
    ddq[0, 0] = 1.0
    tau, base_acc = dynamics.joint_torques(q_full[None], np.zeros((1, 13)), ddq, np.zeros((1, 7)))
    assert tau[0, 0] > 0 and base_acc[0, 5] < 0  # joint 1 axis is the base z axis at the mount
    assert base_acc[0, 5] == pytest.approx(-tau[0, 0] / 1e5, rel=0.05)  # ~ -tau / I_base,zz


def test_base_rows_vanish_along_a_simulated_run(paper_model, default_runs):
    """The same check on the series a run returns (its q, v, theta_ddot, a_b, tau and T_f)."""
    dynamics = orbital_dynamics(paper_model)
    s = default_runs["gpm"].series
    q = np.column_stack([s["base_position"], s["base_orientation"], s["q"]])
    v = np.column_stack([s["base_velocity"], s["dq"]])
    for k in range(1, len(q), 13):
        forces = dynamics.generalized_forces(q[k], v[k], np.concatenate([s["base_acceleration"][k], s["ddq"][k]]))
        scale = np.abs(forces[6:]).max() + 1.0
        assert np.abs(forces[:6]).max() < 1e-10 * scale
        assert np.allclose(forces[6:], s["tau"][k] - s["friction"][k], atol=1e-9 * scale)
    assert np.allclose(s["ddq"][1:], np.diff(s["dq"], axis=0) / 0.1)
