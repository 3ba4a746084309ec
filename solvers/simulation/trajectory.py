"""The commanded end-effector motion: straight line, SO(3) geodesic, quintic timing, CLIK.

From the start pose ``(p_0, R_0)`` to the goal ``(p_f, R_f)`` over ``[0, T]``:

    s(t)  = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = t / T        (zero rate and acceleration at both ends)
    p(t)  = p_0 + s(t) (p_f - p_0)
    R(t)  = R_0 exp(s(t) [w]_x),             w = log(R_0^T R_f)  (the geodesic of SO(3))
    x_dot = [s_dot (p_f - p_0);  s_dot R_0 w]                    (inertial frame; R(t) w = R_0 w)

The commanded twist adds closed-loop inverse kinematics so integration drift cannot accumulate:

    x_dot_cmd = x_dot + K e,   e = [p(t) - p;  log(R(t) R^T)]   (both in inertial axes),

which, for a task met exactly, makes the error decay as ``(1 - K h)^k`` per control period ``h``.
The simulation loop computes it with the compiled ``solvers._kinematics.commanded_twist``;
:func:`commanded_twist` here is its reference.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

ORIENTATION_CONVENTIONS = ("rpy", "rotvec")


def goal_rotation(orientation, convention: str) -> np.ndarray:
    """The goal orientation as a rotation matrix.

    ``rpy``: roll, pitch, yaw in rad with R = Rz(yaw) Ry(pitch) Rx(roll) (Pinocchio's
    rpyToMatrix); ``rotvec``: a rotation vector (axis times angle, rad).
    """
    orientation = np.asarray(orientation, dtype=float)
    if convention == "rpy":
        return pin.rpy.rpyToMatrix(*orientation)
    if convention == "rotvec":
        return pin.exp3(orientation)
    raise ValueError(f"unknown orientation convention {convention!r}")


def quintic(t: float, duration: float) -> tuple[float, float]:
    """Quintic time scaling s(t) in [0, 1] and its rate s_dot (1/s), clamped outside [0, T]."""
    tau = min(max(t / duration, 0.0), 1.0)
    s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    s_dot = 30.0 * tau * tau * (1.0 - tau) ** 2 / duration
    return s, s_dot


class StraightLinePath:
    """Straight line in position, geodesic in orientation, quintic in time (module docstring)."""

    def __init__(self, start_position, start_rotation, goal_position, goal_rotation_, duration: float):
        self.start_position = np.asarray(start_position, dtype=float).copy()
        self.start_rotation = np.asarray(start_rotation, dtype=float).copy()
        self.goal_position = np.asarray(goal_position, dtype=float).copy()
        self.goal_rotation = np.asarray(goal_rotation_, dtype=float).copy()
        self.duration = float(duration)
        self.displacement = self.goal_position - self.start_position
        self.rotation_vector = pin.log3(self.start_rotation.T @ self.goal_rotation)
        self._angular_direction = self.start_rotation @ self.rotation_vector

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired position (3,), rotation (3, 3) and feed-forward twist [v; omega] (6,) at t."""
        s, s_dot = quintic(t, self.duration)
        position = self.start_position + s * self.displacement
        rotation = self.start_rotation @ pin.exp3(s * self.rotation_vector)
        twist = np.concatenate([s_dot * self.displacement, s_dot * self._angular_direction])
        return position, rotation, twist


    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`at` for a whole time grid at once: positions (N, 3), rotations (N, 3, 3), twists (N, 6)."""
        tau = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        s_dot = 30.0 * tau**2 * (1.0 - tau) ** 2 / self.duration
        positions = self.start_position + s[:, None] * self.displacement
        rotations = self.start_rotation @ Rotation.from_rotvec(s[:, None] * self.rotation_vector).as_matrix()
        twists = np.hstack([s_dot[:, None] * self.displacement, s_dot[:, None] * self._angular_direction])
        return positions, rotations, twists


def pose_error(desired_position, desired_rotation, position, rotation) -> np.ndarray:
    """e = [p_d - p; log(R_d R^T)] (6,): metres and rad, inertial axes."""
    return np.concatenate([desired_position - position, pin.log3(desired_rotation @ rotation.T)])


def commanded_twist(desired_position, desired_rotation, feed_forward, position, rotation, gain: float) -> np.ndarray:
    """CLIK: x_dot_cmd = x_dot + K e, e = :func:`pose_error` (6,). The reference of
    ``solvers._kinematics.commanded_twist``, which the simulation loop calls."""
    return gain * pose_error(desired_position, desired_rotation, position, rotation) + feed_forward


def orientation_distance(rotation_a, rotation_b) -> float:
    """Geodesic angle between two rotations, rad in [0, pi]."""
    return float(np.linalg.norm(pin.log3(np.asarray(rotation_a).T @ np.asarray(rotation_b))))
