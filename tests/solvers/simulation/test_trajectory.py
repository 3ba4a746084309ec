"""The commanded path: quintic timing, straight line, SO(3) geodesic, and its feed-forward twist."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from solvers.simulation.trajectory import StraightLinePath, goal_rotation, orientation_distance, pose_error, quintic


def test_quintic_has_zero_rate_and_acceleration_at_both_ends():
    T, eps = 40.0, 1e-5
    assert quintic(0.0, T) == (0.0, 0.0) and quintic(T, T) == (1.0, 0.0)
    for t in (0.0, T):
        # one-sided second difference of s_dot: the acceleration vanishes at the ends
        inner = eps if t == 0.0 else T - eps
        assert abs(quintic(inner, T)[1]) < 1e-8
    for t in np.linspace(0.5, 39.5, 9):
        s_plus, s_minus = quintic(t + eps, T)[0], quintic(t - eps, T)[0]
        assert quintic(t, T)[1] == pytest.approx((s_plus - s_minus) / (2 * eps), rel=1e-6)
    assert quintic(20.0, T)[0] == pytest.approx(0.5)


def make_path(rng):
    r0 = pin.exp3(rng.normal(size=3))
    rf = pin.exp3(rng.normal(size=3))
    return StraightLinePath(rng.normal(size=3), r0, rng.normal(size=3), rf, 10.0), r0, rf


def test_path_ends_at_the_given_poses_and_follows_the_geodesic(rng):
    path, r0, rf = make_path(rng)
    p, r, twist = path.at(0.0)
    assert np.allclose(p, path.start_position) and np.allclose(r, r0) and not twist.any()
    p, r, twist = path.at(10.0)
    assert np.allclose(p, path.goal_position) and np.allclose(r, rf) and not twist.any()
    total = orientation_distance(r0, rf)
    for t in (2.0, 5.0, 7.5):
        s = quintic(t, 10.0)[0]
        p, r, _ = path.at(t)
        # on the geodesic: the angle travelled splits in proportion s : 1 - s
        assert orientation_distance(r0, r) == pytest.approx(s * total, abs=1e-9)
        assert orientation_distance(r, rf) == pytest.approx((1 - s) * total, abs=1e-9)
        assert np.allclose(p, path.start_position + s * (path.goal_position - path.start_position))


def test_feed_forward_twist_is_the_derivative_of_the_path(rng):
    path, _, _ = make_path(rng)
    eps = 1e-5
    for t in (1.0, 4.2, 8.8):
        p1, r1, _ = path.at(t + eps)
        p0, r0, _ = path.at(t - eps)
        linear = (p1 - p0) / (2 * eps)
        angular = pin.log3(r1 @ r0.T) / (2 * eps)  # inertial-frame angular velocity
        twist = path.at(t)[2]
        assert np.allclose(twist, np.concatenate([linear, angular]), atol=1e-7)


def test_goal_rotation_conventions(rng):
    roll, pitch, yaw = 0.3, -0.5, -2.0
    rz = Rotation.from_euler("z", yaw).as_matrix()
    ry = Rotation.from_euler("y", pitch).as_matrix()
    rx = Rotation.from_euler("x", roll).as_matrix()
    assert np.allclose(goal_rotation((roll, pitch, yaw), "rpy"), rz @ ry @ rx)
    vec = rng.normal(size=3)
    assert np.allclose(goal_rotation(vec, "rotvec"), Rotation.from_rotvec(vec).as_matrix())
    with pytest.raises(ValueError):
        goal_rotation(vec, "quaternion")


def test_pose_error_closes_the_gap(rng):
    """Applying the error as a correction (left-multiplied rotation) reaches the desired pose."""
    p, pd = rng.normal(size=3), rng.normal(size=3)
    r, rd = pin.exp3(rng.normal(size=3)), pin.exp3(0.5 * rng.normal(size=3))
    e = pose_error(pd, rd, p, r)
    assert np.allclose(p + e[:3], pd)
    assert np.allclose(pin.exp3(e[3:]) @ r, rd)
    assert np.allclose(pose_error(p, r, p, r), 0.0, atol=1e-12)


def test_sampling_a_grid_equals_pointwise_evaluation(rng):
    path, _, _ = make_path(rng)
    t = np.linspace(-1.0, 11.0, 37)  # includes clamped times outside [0, T]
    positions, rotations, twists = path.sample(t)
    for k, tk in enumerate(t):
        p, r, w = path.at(tk)
        assert np.allclose(positions[k], p, atol=1e-12) and np.allclose(rotations[k], r, atol=1e-12)
        assert np.allclose(twists[k], w, atol=1e-12)
