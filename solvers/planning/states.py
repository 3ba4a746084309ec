"""Each candidate's own state at one control step, through the simulator's kinematics.

A candidate is one closed-loop history: its configuration q_k (base pose and joints) is where
its own commands took the robot. At sample k, for each candidate (eqs. 2-4 and the CLIK of the
simulator, :mod:`solvers.simulation.runner`):

    pose, J*, J_bm         = model.step_kinematics(q_k)
    x_dot_cmd              = x_dot_path + K e(pose)                      (inertial frame)
    p = J*^+ x_dot_cmd, n  = the minimum-norm solution and the unit vector of ker J*
    lower, upper           = the joint limits' velocity box at q_k over one period

and the command theta_dot(zeta) = p + zeta n of every child. ``n`` is given the sign that keeps
it continuous along the candidate's history (ker J*'s unit vector has none of its own).

The drive torque of a child on the kinematic plant (:mod:`solvers.simulation.dynamics`: the base
rows of eq. 7 eliminated, zero gravity) is, without friction,

    tau = f_m + J_bm^T f_b,   f = M(q) [0; theta_ddot] + c(q, v),
    v = [J_bm theta_dot; theta_dot],   theta_ddot = (theta_dot - theta_dot_{k-1}) / h

(0 at k = 0, as the plant's series). f is affine in theta_ddot and quadratic in v, both affine in
zeta, so tau(zeta) = T0 + zeta T1 + zeta^2 T2 exactly, from f at zeta = 0, 1 and -1
(:meth:`~solvers.simulation.dynamics.OrbitalDynamics.generalized_forces`, three rnea calls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linalg import minimum_norm_solution
from ..simulation.dynamics import orbital_dynamics
from .. import _kinematics  # after ..simulation, which loads the Pinocchio libraries it links against
from .problem import PlanProblem

#: What the kinematics of a state gone wrong may raise (a non-finite configuration or Jacobian).
_NUMERIC_ERRORS = (np.linalg.LinAlgError, ValueError, FloatingPointError, ArithmeticError)


@dataclass(frozen=True)
class StepStates:
    """Per candidate (B of them) at one sample: p (B, n), n (B, n), J_bm (B, 6, n), the box
    (B, n) each, the torque coefficients (B, 3, n) of tau(zeta) and ``damped`` (B,): J* near-
    singular (its damped pseudo-inverse meets the task only approximately)."""

    particular: np.ndarray
    normal: np.ndarray
    base_jacobian: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    torque: np.ndarray
    damped: np.ndarray


def evaluate(problem: PlanProblem, k: int, configurations: np.ndarray, normals: np.ndarray,
             commands: np.ndarray) -> StepStates:
    """The :class:`StepStates` of the candidates at sample ``k``: their ``configurations`` (B, nq),
    the normals of their previous step (B, n; any at k = 0) and their previous commands (B, n)."""
    model = problem.model
    count, n = commands.shape
    out = StepStates(np.empty((count, n)), np.empty((count, n)), np.empty((count, 6, n)), np.empty((count, n)),
                     np.empty((count, n)), np.empty((count, 3, n)), np.zeros(count, dtype=bool))
    position_d, rotation_d, twist_d = (part[k] for part in problem.desired)
    gain = problem.scenario.clik_gain
    for i in range(count):
        q = configurations[i]
        try:
            position, rotation, jacobian, base_jacobian = model.step_kinematics(q)
            twist = _kinematics.commanded_twist(position_d, rotation_d, twist_d, position, rotation, gain)
            pinv, particular = minimum_norm_solution(jacobian, twist)
            lower, upper = problem.box(q[7:])
        except _NUMERIC_ERRORS:  # a state the kinematics cannot take: the candidate keeps no bound
            out.particular[i], out.normal[i], out.base_jacobian[i] = commands[i], normals[i], 0.0
            out.lower[i], out.upper[i], out.damped[i] = -np.inf, np.inf, True
            continue
        normal = pinv.null_rows[0] if pinv.null_rows.shape[0] else np.zeros(n)
        if k > 0 and float(normal @ normals[i]) < 0.0:
            normal = -normal
        out.particular[i], out.normal[i], out.base_jacobian[i] = particular, normal, base_jacobian
        out.lower[i], out.upper[i] = lower, upper
        out.damped[i] = pinv.damped or pinv.null_rows.shape[0] != 1 or not np.all(np.isfinite(particular))
    out.torque[:] = _torque_coefficients(problem, k, configurations, out, commands)
    return out


def _torque_coefficients(problem: PlanProblem, k: int, configurations: np.ndarray, states: StepStates,
                         previous: np.ndarray) -> np.ndarray:
    """(T0, T1, T2) (B, 3, n) of tau(zeta) = T0 + zeta T1 + zeta^2 T2 (module docstring): f at
    zeta = 0, 1, -1 with v = v0 + zeta v1, theta_ddot = a0 + zeta a1."""
    dynamics = orbital_dynamics(problem.model)
    jb, p, n = states.base_jacobian, states.particular, states.normal
    v0 = np.concatenate([np.einsum("bij,bj->bi", jb, p), p], axis=1)
    v1 = np.concatenate([np.einsum("bij,bj->bi", jb, n), n], axis=1)
    a0, a1 = np.zeros_like(v0), np.zeros_like(v1)
    if k > 0:
        a0[:, 6:] = (p - previous) / problem.period
        a1[:, 6:] = n / problem.period
    forces = np.zeros((p.shape[0], 3, v0.shape[1]))
    for i, q in enumerate(configurations):
        if states.damped[i] and not np.all(np.isfinite(q)):
            continue  # a broken state (it keeps no bound, .objective's F): no torque to speak of
        forces[i, 0] = dynamics.generalized_forces(q, v0[i], a0[i])
        forces[i, 1] = dynamics.generalized_forces(q, v0[i] + v1[i], a0[i] + a1[i])
        forces[i, 2] = dynamics.generalized_forces(q, v0[i] - v1[i], a0[i] - a1[i])
    tau = forces[:, :, 6:] + np.einsum("bzi,bij->bzj", forces[:, :, :6], jb)  # f_m + J_bm^T f_b
    middle, plus, minus = tau[:, 0], tau[:, 1], tau[:, 2]
    return np.stack([middle, 0.5 * (plus - minus), 0.5 * (plus + minus) - middle], axis=1)
