"""Independent physics for checking HTTP answers: momentum from Pinocchio's centroidal map, and
end-effector motion by finite differences of the forward kinematics (no code path of solvers.model
beyond the Pinocchio model itself)."""

import numpy as np
import pinocchio as pin


def momentum_conserving_velocity(model, q_full: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """[v_b; dq] with zero total momentum: solve A_g[:, :6] v_b = -A_g[:, 6:] dq (CCRBA)."""
    data = model.model.createData()
    centroidal = pin.computeCentroidalMap(model.model, data, q_full)
    base = np.linalg.solve(centroidal[:, :6], -centroidal[:, 6:] @ dq)
    return np.concatenate([base, dq])


def total_momentum(model, q_full: np.ndarray, v: np.ndarray) -> np.ndarray:
    data = model.model.createData()
    return np.asarray(pin.computeCentroidalMomentum(model.model, data, q_full, v).vector)


def ee_pose(model, q_full: np.ndarray) -> pin.SE3:
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q_full)
    return data.oMf[model.ee_frame_id].copy()


def ee_twist_by_finite_difference(model, q_full: np.ndarray, v: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """[v; omega] of the end effector, inertial frame, by central differences along v."""
    before = ee_pose(model, pin.integrate(model.model, q_full, -step * v))
    after = ee_pose(model, pin.integrate(model.model, q_full, step * v))
    linear = (after.translation - before.translation) / (2 * step)
    angular = pin.log3(after.rotation @ before.rotation.T) / (2 * step)
    return np.concatenate([linear, angular])


def performance_index(dq: np.ndarray, stribeck_velocity: float) -> float:
    """Paper eq. 9: H = sum_i 1 / (dq_i^2 - v_s^2)^2."""
    return float(np.sum(1.0 / (dq * dq - stribeck_velocity**2) ** 2))
