"""What one plan is searched over: the scenario's grid of control steps and everything on it that
does not depend on the motion.

A plan covers the samples t_k = k h, k = 0..N, of a scenario (:class:`solvers.simulation.Scenario`)
on the kinematic plant, the one the paper simulates: the command is the motion. At each sample the
stepper's window weight w_k (:func:`solvers.stepping.window_weights`: 1 in [t1, t2], ramped over
the scenario's ``window_blend`` for the qp, 2 s by default, on either side, 0 elsewhere) blends
the planned answer with pinv, so the
command is theta_dot_k = p_k + w_k z_k n_k on the line of the state's task, and where w_k = 0 it
is p_k itself. The path (CLIK target), the window masks of the metrics and the joint limits are
the simulator's own (:mod:`solvers.simulation.runner`, :mod:`solvers.simulation.metrics`,
:mod:`solvers.limits`).

The ramp out of the window needs foresight: with w falling to 0 the command must be back at pinv
by the first sample with w = 0, changing by at most a_max h per step. :meth:`PlanProblem.brake`
bounds the commanded null-space rate zeta = w z at sample k so that this stays possible:

    |zeta_k| <= min over the ramp-out samples j >= k of  (w_j c + (j - k) BRAKE_FRACTION a_max h),

c the candidate's own reach along ker J within the joint limits' box at k (taken as the box of
the samples ahead), BRAKE_FRACTION < 1 leaving room for the task's own change per step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..limits import velocity_bounds
from ..model import FreeFloatingModel
from ..resolvers.base import FLOOR_TOLERANCE
from ..robot import JointLimits
from ..simulation.metrics import window_mask
from ..simulation.runner import check_joints, scenario_path
from ..simulation.scenario import Scenario, ScenarioError
from ..stepping import window_weights

#: The resolver that follows plans, whose window ramps a plan has (the qp's ``plan`` policy).
FOLLOWER = "qp"
#: Share of a_max h per step the brake counts on for bringing the null-space rate back to 0.
BRAKE_FRACTION = 0.5


@dataclass(frozen=True)
class PlanProblem:
    """The motion-independent data of one plan.

    Attributes:
        model: the robot (built once by the caller).
        scenario: the scenario, on the kinematic plant, its window ramps explicit.
        limits: the joint limits every command is kept within.
        max_acceleration: a_max, rad/s^2: every joint's command changes by at most a_max h per step.
        window_blend: the window's ramps, s.
        t: sample times (N+1,), s.
        weights: window weights w_k (N+1,).
        inside: samples in [t1, t2] (the metrics' window).
        steps_inside: samples k with k - 1 and k both inside (the metrics' steps).
        desired: the path sampled at t: positions (N+1, 3), rotations (N+1, 3, 3), twists (N+1, 6).
        start: the configuration at t = 0 (base pose and joint angles).
        floors: each joint's v_s (1 - FLOOR_TOLERANCE), rad/s: below it a joint is in the band.
        speed_limits: each joint's velocity limit, rad/s (inf where none).
        ramp_out: the samples after the window with w < 1 up to the first with w = 0.
    """

    model: FreeFloatingModel
    scenario: Scenario
    limits: JointLimits
    max_acceleration: float
    window_blend: float
    t: np.ndarray
    weights: np.ndarray
    inside: np.ndarray
    steps_inside: np.ndarray
    desired: tuple
    start: np.ndarray
    floors: np.ndarray
    speed_limits: np.ndarray
    ramp_out: np.ndarray

    @classmethod
    def build(cls, model: FreeFloatingModel, scenario: Scenario, limits: JointLimits,
              max_acceleration: float) -> PlanProblem:
        """The problem of ``scenario`` (any plant: the plan is made on the kinematic one; the window
        ramps are the qp's, :meth:`~solvers.simulation.Scenario.window_blend_for`)."""
        check_joints(model, scenario)
        if model.dof != 7:
            raise ScenarioError("robot", f"a plan needs a one-dimensional null space, a 7-joint arm on the 6-D pose task; "
                                f"{model.robot.name!r} has {model.dof} joints")
        if scenario.task != "pose":
            raise ScenarioError("task", "a plan needs the 6-D pose task (its null space is the line it searches), "
                                f"got {scenario.task!r}")
        if isinstance(scenario.stribeck_velocity, tuple) and len(set(scenario.stribeck_velocity)) > 1:
            raise ScenarioError("stribeck_velocity", "a plan takes one v_s for every joint")
        window_blend = scenario.window_blend_for(FOLLOWER)
        scenario = scenario.with_changes(plant="kinematic", window_blend=window_blend)
        h = scenario.control_period
        t = np.arange(scenario.steps + 1) * h
        weights = window_weights(t, scenario.window, window_blend, h)
        inside = window_mask(t, scenario.window, h)
        steps_inside = np.concatenate([[False], inside[1:] & inside[:-1]])
        _, desired, _, _ = scenario_path(model, scenario, t)
        start = model.configuration(scenario.q0, scenario.base_position, scenario.base_orientation)
        floors = scenario.joint_stribeck_velocity(model.dof) * (1.0 - FLOOR_TOLERANCE)
        return cls(model, scenario, limits, float(max_acceleration), float(window_blend), t, weights, inside,
                   steps_inside, tuple(np.asarray(part) for part in desired), start, floors,
                   np.asarray(limits.velocity, dtype=float), _ramp_out(weights))

    @property
    def period(self) -> float:
        return self.scenario.control_period

    @property
    def reach(self) -> float:
        """a_max h, rad/s: the most any joint's command changes in one step."""
        return self.max_acceleration * self.period

    @property
    def samples(self) -> int:
        return self.t.shape[0]

    def box(self, joint_angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), rad/s: the joint limits' velocity box at ``joint_angles`` over one
        period, the stepper's (:func:`solvers.limits.velocity_bounds`)."""
        bounds = velocity_bounds(self.limits, joint_angles, self.period, self.scenario.position_limit_gain)
        return bounds.lower, bounds.upper

    def brake(self, k: int, extent: np.ndarray) -> np.ndarray:
        """The bound on |zeta_k| of the module docstring for candidates whose reach along ker J
        within the box is ``extent`` (B,) rad/s (>= 0); inf where no ramp-out lies ahead."""
        ahead = self.ramp_out[self.ramp_out >= k]
        if ahead.size == 0:
            return np.full(extent.shape, np.inf)
        slope = BRAKE_FRACTION * self.reach * (ahead - k)
        return (self.weights[ahead][None, :] * extent[:, None] + slope[None, :]).min(axis=1)


def _ramp_out(weights: np.ndarray) -> np.ndarray:
    """The samples after the last w = 1 with w < 1, up to and including the first w = 0."""
    full = np.flatnonzero(weights >= 1.0)
    if full.size == 0:
        return np.zeros(0, dtype=int)
    after = np.arange(full[-1] + 1, weights.shape[0])
    zero = np.flatnonzero(weights[after] <= 0.0)
    return after if zero.size == 0 else after[:zero[0] + 1]
