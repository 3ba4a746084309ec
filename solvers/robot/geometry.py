"""DH geometry: the placement of one modified-DH row, and the URDF / Pinocchio roll-pitch-yaw convention.

Craig's *modified* DH, as the paper's Table 1 must be read: row ``i`` holds
``(alpha_{i-1}, a_{i-1}, theta_offset_i, d_i)`` and joint ``i`` is placed in joint ``i-1``'s frame at

    ^{i-1}T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_offset_i) Tz(d_i) Rz(theta_i).
"""

from __future__ import annotations

import numpy as np

from .description import DHRow


def dh_placement(row: DHRow) -> np.ndarray:
    """4x4 homogeneous ``Rx(alpha) Tx(a) Rz(theta_offset) Tz(d)`` of one modified-DH row."""
    ca, sa = np.cos(row.alpha), np.sin(row.alpha)
    ct, st = np.cos(row.theta_offset), np.sin(row.theta_offset)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    rot_z = np.array([[ct, -st, 0.0], [st, ct, 0.0], [0.0, 0.0, 1.0]])
    transform = np.eye(4)
    transform[:3, :3] = rot_x @ rot_z
    # Rx(alpha) Tx(a) Rz Tz(d): Tx commutes with Rx, and Tz(d) is applied in the rotated frame.
    transform[:3, 3] = np.array([row.a, 0.0, 0.0]) + transform[:3, :3] @ np.array([0.0, 0.0, row.d])
    return transform


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll), the URDF / Pinocchio rpy convention."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def matrix_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """Inverse of :func:`rpy_matrix` (pitch in [-pi/2, pi/2]).

    At pitch = +-pi/2 (gimbal lock, e.g. the paper's Rx(pi/2) Rz(pi/2) rows) roll and yaw are not
    separable; yaw is set to 0 and roll read from R = Ry(pitch) Rx(roll).
    """
    cos_pitch = float(np.hypot(rotation[0, 0], rotation[1, 0]))
    pitch = float(np.arctan2(-rotation[2, 0], cos_pitch))
    if cos_pitch < 1e-9:
        return float(np.arctan2(-rotation[1, 2], rotation[1, 1])), pitch, 0.0
    roll = float(np.arctan2(rotation[2, 1], rotation[2, 2]))
    yaw = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return roll, pitch, yaw
