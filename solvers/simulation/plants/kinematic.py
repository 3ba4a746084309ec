"""The kinematic plant: the resolved joint rate is the motion (the paper's simulation).

Over each control period ``[t_k, t_k+1]`` the joints move at exactly theta_dot_cmd,k and the base
follows by momentum conservation, ``v_k = [J_bm theta_dot_k; theta_dot_k]`` (eq. 4,
``solvers._native.momentum_velocity``), integrated as ``q_{k+1} = integrate(q_k, v_k h)`` on the
free-flyer configuration (Lie-group exponential, :meth:`FreeFloatingModel.integrate`), each one
compiled call. The measured rate at t_k is the previous command (the joints have no dynamics of
their own).

Friction and torques do not feed back into the motion, so they are computed after the loop over the
whole series: the joint rate ramps linearly between samples (``theta_ddot_k = (theta_dot_k -
theta_dot_{k-1}) / h``, 0 at k = 0), the LuGre state is advanced with sub-steps over each ramp
(:func:`solvers.friction.friction_series`) and the drive torques come from the free-floating
dynamics (:mod:`..dynamics`, eq. 7).
"""

from __future__ import annotations

import numpy as np

from ... import _native
from ...friction import friction_series
from ...model import FreeFloatingModel
from ..dynamics import orbital_dynamics


class KinematicPlant:
    """Exact integration of the command; friction and torques after the run."""

    name = "kinematic"

    def __init__(self, model: FreeFloatingModel, scenario):
        self.model = model
        self.scenario = scenario
        self.q_full = np.empty(model.model.nq)
        self.dq = np.zeros(model.dof)
        self._velocity = np.zeros(model.model.nv)

    def start(self, q_full: np.ndarray) -> None:
        self.q_full = np.array(q_full, dtype=float)
        self.dq = np.zeros(self.model.dof)

    def sample(self, k: int, dq_cmd: np.ndarray, base_jacobian: np.ndarray) -> np.ndarray:
        self._velocity = velocity = _native.momentum_velocity(base_jacobian, dq_cmd)
        return velocity

    def advance(self, k: int, dq_cmd: np.ndarray, period: float) -> None:
        self.q_full = self.model.integrate(self.q_full, self._velocity, period)
        self.dq = dq_cmd

    def series(self, q_series: np.ndarray, v_series: np.ndarray, dq_cmd: np.ndarray) -> dict[str, np.ndarray]:
        scenario = self.scenario
        h = scenario.control_period
        joint_dq = v_series[:, 6:]
        ddq = np.zeros_like(joint_dq)
        ddq[1:] = np.diff(joint_dq, axis=0) / h
        friction, bristle = friction_series(
            joint_dq, h, scenario.friction, scenario.friction_stribeck_velocity,
            substeps=scenario.friction_substeps, seed=scenario.seed,
        )
        friction *= scenario.joint_friction_scale(self.model.dof)
        tau, base_acceleration = orbital_dynamics(self.model).joint_torques(q_series, v_series, ddq, friction)
        return {"ddq": ddq, "tau": tau, "friction": friction, "bristle": bristle, "base_acceleration": base_acceleration}
