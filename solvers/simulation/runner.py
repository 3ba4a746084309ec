"""Run a scenario with a resolver: the control loop over a plant (:mod:`.plants`).

Each control sample ``t_k = k h`` (k = 0..N):

1. the plant's *measured* state: configuration q_k (base pose included) and joint rates;
2. kinematics at q_k: end-effector pose, J* (eq. 4) and J_bm;
3. commanded twist from the path plus CLIK on the measured pose (:mod:`.trajectory`);
4. ``theta_dot_cmd,k`` from the run's :class:`~solvers.stepping.CommandStepper`, the object the
   service's routes step too: J*, x_dot_cmd, the measured ``q_k`` (for the joint limits' box over
   one period), theta_dot_now (the measured rate or, ``servo.dq_now = "command"`` and on the
   kinematic plant, the previous command) and the window weight w_k of the optimisation window
   [t1, t2] with its ramps (:func:`~solvers.stepping.window_weights`);
5. the plant records the sample and moves over [t_k, t_k+1] under the command: exactly at the
   commanded rate (``kinematic``), or through its dynamics, friction and joint servo (``servo``).

Torques, friction and accelerations per sample come from the plant at the end (:meth:`Plant.series`).

On the kinematic plant, with a resolver whose step is compiled, steps 2-5 run compiled, many
samples per call (:mod:`.compiled`); the Python loop here takes the samples that loop leaves, and
every sample of every other run.
"""

from __future__ import annotations

import time
from typing import Callable, Iterable

import numpy as np
from scipy.spatial.transform import Rotation

from ..band import fewest_in_band_series
from ..model import FreeFloatingModel
from .. import _kinematics  # after ..model, which loads the Pinocchio libraries it links against
from ..robot import JointLimits
from ..resolvers.base import FLOOR_TOLERANCE, Status
from ..stepping import CommandStepper, StepSettings, window_weights
from .compiled import compiled_loop
from .metrics import summarize, window_mask
from .plants import make_plant
from .result import SimulationResult
from .scenario import Scenario, ScenarioError
from .trajectory import StraightLinePath, goal_rotation

#: progress callbacks per run, at most (about every 1 %).
PROGRESS_UPDATES = 100


class SimulationCancelled(Exception):
    """``should_stop()`` returned true; ``step`` is the control step at which the run stopped."""

    def __init__(self, step: int, steps: int):
        super().__init__(f"simulation cancelled at step {step} of {steps}")
        self.step, self.steps = step, steps


def band_speed_limit(limits: JointLimits):
    """The joint speed limits the band-free floor is computed with (rad/s, per joint), or None.

    The run's velocity limits (the robot's, or a request's tighter ones); without any, a band-free
    theta_dot almost always exists (far enough along ker J every joint is fast), so the floor is
    then only what the kinematics alone force.
    """
    velocity = np.asarray(limits.velocity, dtype=float)
    return None if np.all(np.isinf(velocity)) else velocity


#: Status -> the code the recorder keeps (the compiled loop's, command_step.hpp's StepStatus).
STATUS_CODES = {status: code for code, status in enumerate(Status)}
STATUS_NAMES = np.array([status.value for status in Status])


class _Recorder:
    """The per-sample arrays of one run of ``samples`` samples, written one control step at a time
    (by the Python loop's :meth:`record`, or in place by the compiled loop: :meth:`record_into`)."""

    def __init__(self, model: FreeFloatingModel, samples: int, task_rows: int):
        n = model.dof
        self.q = np.empty((samples, model.model.nq))
        self.v = np.empty((samples, model.model.nv))
        self.ee_position = np.empty((samples, 3))
        self.ee_rotation = np.empty((samples, 3, 3))
        self.jacobian = np.empty((samples, task_rows, n))  # each step's task, for the band-free floor
        self.twist = np.empty((samples, task_rows))
        self.dq_now = np.empty((samples, n))
        self.dq_cmd = np.empty((samples, n))
        self.residual = np.empty(samples)
        self.solve_us = np.empty(samples)
        self.status = np.zeros(samples, dtype=np.int8)  # STATUS_CODES
        self.limited = np.zeros((samples, n), dtype=bool)
        self.limit_scale = np.ones(samples)

    def record_into(self, loop) -> None:
        """Let the compiled ``loop`` write its samples into these arrays."""
        loop.record_into(self.q, self.v, self.ee_position, self.ee_rotation, self.jacobian, self.twist, self.dq_now,
                         self.dq_cmd, self.residual, self.solve_us, self.status, self.limited, self.limit_scale)

    def record(self, k: int, q_full, position, rotation, jacobian, twist, dq_now, result, velocity):
        """Sample k: the measured state, the step's inputs and the stepper's answer."""
        self.q[k], self.v[k], self.ee_position[k], self.ee_rotation[k] = q_full, velocity, position, rotation
        self.jacobian[k], self.twist[k], self.dq_now[k] = jacobian, twist, dq_now
        self.dq_cmd[k] = result.dq
        diagnostics = result.diagnostics
        self.residual[k], self.solve_us[k] = diagnostics.task_residual, diagnostics.solve_time_us
        self.status[k] = STATUS_CODES[result.status]
        if diagnostics.limited_joints:
            self.limited[k, list(diagnostics.limited_joints)] = True
            self.limit_scale[k] = diagnostics.limit_scale


def simulate(
    model: FreeFloatingModel,
    scenario: Scenario,
    resolver,
    *,
    progress: Callable[[float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    band_limit=None,
    limits: JointLimits | None = None,
    plan=None,
    compiled: bool = True,
) -> SimulationResult:
    """Run ``scenario`` with ``resolver`` on ``model`` (built once by the caller, reused here).

    ``limits``: the joint limits every command is kept within (default the robot's, ``model.limits``).
    ``band_limit``: the joint speed limits (rad/s, one or per joint) of the band-free floor; None
    for the velocity limits of ``limits`` (:func:`band_speed_limit`). ``plan``: the plan the run
    follows (:class:`solvers.planning.Plan`); None: a resolver that follows plans (the qp's
    ``plan`` sign policy) has one made first (:func:`solvers.planning.plan_for_resolver`).
    """
    started = time.perf_counter()
    check_joints(model, scenario)
    limits = model.limits if limits is None else limits
    if plan is None:
        plan, progress = _plan_first(model, scenario, resolver, limits, progress, should_stop)
    h, samples = scenario.control_period, scenario.steps + 1
    t = np.arange(samples) * h
    stepper = CommandStepper(resolver, StepSettings(scenario.stribeck_velocity, limits, h, scenario.position_limit_gain),
                             model.dof, plan=plan, compiled=compiled)
    weights = window_weights(t, scenario.window, scenario.window_blend_for(getattr(resolver, "name", "")), h)
    start, desired, goal_position, goal_rot = scenario_path(model, scenario, t)
    recorder = _Recorder(model, samples, 3 if scenario.task == "position" else 6)
    plant = make_plant(model, scenario)
    plant.start(model.configuration(scenario.q0, scenario.base_position, scenario.base_orientation))
    loop = compiled_loop(model, scenario, resolver, plan, plant, limits, desired, weights) if compiled else None
    if loop is not None:
        recorder.record_into(loop)
    _control_loop(model, scenario, stepper, plant, start, desired, weights.tolist(), recorder, progress, should_stop,
                  loop)
    series = _series(model, scenario, t, weights, desired, recorder, plant, limits, band_limit)
    if progress is not None:
        progress(1.0)
    summary = summarize(series, scenario, goal_position, goal_rot, time.perf_counter() - started)
    return SimulationResult(getattr(resolver, "name", type(resolver).__name__), scenario, summary, series,
                            model.joint_names, model.robot.joint_types)


def check_joints(model: FreeFloatingModel, scenario: Scenario) -> None:
    """:class:`ScenarioError` naming ``q0`` unless it has one angle per joint of ``model``."""
    if len(scenario.q0) != model.dof:
        raise ScenarioError("q0", f"must have {model.dof} entries (one per joint of {model.robot.name}), "
                            f"got {len(scenario.q0)}")


def scenario_path(model: FreeFloatingModel, scenario: Scenario, t: np.ndarray):
    """``(start, desired, goal_position, goal_rotation)``: the kinematics at the scenario's initial
    state, the path sampled at ``t`` (:meth:`.trajectory.StraightLinePath.sample`: position,
    rotation, feed-forward twist, inertial frame) and the goal. The path does not depend on the
    motion: it is sampled once for the whole grid."""
    start = model.kinematics(model.configuration(scenario.q0, scenario.base_position, scenario.base_orientation))
    goal_position = np.asarray(scenario.target_pose[:3])
    goal_rot = goal_rotation(scenario.target_pose[3:], scenario.orientation_convention)
    path = StraightLinePath(start.ee_position, start.ee_rotation, goal_position, goal_rot, scenario.duration)
    return start, path.sample(t), goal_position, goal_rot


def _plan_first(model, scenario, resolver, limits, progress, should_stop):
    """``(plan, progress)``: the plan ``resolver`` follows, made here (None when it follows none),
    and the progress callback of the run after it (planning reports the first half)."""
    from ..planning import follows_plans, plan_for_resolver  # the planner rolls its plans out through here

    if not follows_plans(resolver):
        return None, progress
    half = None if progress is None else (lambda fraction: progress(0.5 * fraction))
    plan = plan_for_resolver(model, scenario, resolver, limits=limits, progress=half, should_stop=should_stop)
    return plan, None if progress is None else (lambda fraction: progress(0.5 + 0.5 * fraction))


def _control_loop(model, scenario, stepper: CommandStepper, plant, start, desired, weights, recorder: _Recorder,
                  progress, should_stop, loop=None) -> None:
    """Samples k = 0..N (module docstring): measure, kinematics, CLIK twist, one stepper command,
    record, advance the plant. ``loop`` (:func:`.compiled.compiled_loop`): the compiled loop takes
    the samples it covers, this function the others; None: every sample here, in Python (the
    compiled loop's reference)."""
    steps = scenario.steps
    sample = _PythonSample(model, scenario, stepper, plant, start, desired, weights, recorder)
    report_every = max(1, (steps + 1) // PROGRESS_UPDATES)
    k = 0
    while k <= steps:
        if should_stop is not None and should_stop():
            raise SimulationCancelled(k, steps)
        if loop is None:
            sample(k)
            k += 1
        else:  # up to the next progress report in one compiled call; a sample it leaves, here
            stop = min(steps + 1, (k // report_every + 1) * report_every)
            k, plant.q_full, stepper.command = loop.run(plant.q_full, stepper.command, k, stop)
            stepper.steps = k
            if k < stop:
                plant.dq = stepper.command  # the kinematic plant's measured rate: the last command
                sample(k)
                k += 1
        if progress is not None and (k % report_every == 0 or k == steps + 1):
            progress(0.9 * k / (steps + 1))  # the last 10 % is the plant's torques


class _PythonSample:
    """One sample of the control loop in Python, k = 0..N (module docstring)."""

    def __init__(self, model, scenario, stepper: CommandStepper, plant, start, desired, weights, recorder: _Recorder):
        self.model, self.scenario, self.stepper, self.plant, self.start = model, scenario, stepper, plant, start
        self.weights, self.recorder = weights, recorder
        # Lists of row views: indexing them in the loop creates no new view object per access.
        self.desired_p, self.desired_r, self.feed_forward = (list(series) for series in desired)
        self.position_only = scenario.task == "position"
        self.measured_dq_now = scenario.servo.dq_now == "measured"

    def __call__(self, k: int) -> None:
        plant, stepper, scenario = self.plant, self.stepper, self.scenario
        q_full = plant.q_full
        if k == 0:
            start = self.start
            position, rotation, jacobian, base_jacobian = (
                start.ee_position, start.ee_rotation, start.generalized_jacobian, start.base_jacobian)
        else:  # the lean per-step variant of kinematics(): pose, J*, J_bm only (eqs. 2-4)
            position, rotation, jacobian, base_jacobian = self.model.step_kinematics(q_full)
        twist = _kinematics.commanded_twist(self.desired_p[k], self.desired_r[k], self.feed_forward[k], position,
                                            rotation, scenario.clik_gain)
        if self.position_only:
            jacobian, twist = jacobian[:3], twist[:3]
        dq_now = plant.dq if self.measured_dq_now else stepper.command
        result = stepper.step(jacobian, twist, q_full[7:], dq_now, self.weights[k])  # q_full: [base (7), theta (n)]
        velocity = plant.sample(k, result.dq, base_jacobian)
        self.recorder.record(k, q_full, position, rotation, jacobian, twist, dq_now, result, velocity)
        if k < scenario.steps:
            plant.advance(k, result.dq, scenario.control_period)


def _series(model, scenario, t, weights, desired, recorder: _Recorder, plant, limits, band_limit) -> dict[str, np.ndarray]:
    """The run's series (:class:`.result.SimulationResult`) from what the loop recorded."""
    desired_position, desired_rotation, _ = desired
    n = model.dof
    q_series, v_series, ee_rotation = recorder.q, recorder.v, recorder.ee_rotation
    joint_dq = v_series[:, 6:]
    dynamics = plant.series(q_series, v_series, recorder.dq_cmd)
    floors = scenario.joint_stribeck_velocity(n) * (1.0 - FLOOR_TOLERANCE)
    forced = fewest_in_band_series(recorder.jacobian, recorder.twist, joint_dq, floors,
                                   band_speed_limit(limits) if band_limit is None else band_limit)
    return {
        "t": t,
        "q": q_series[:, 7:].copy(),
        "dq": joint_dq.copy(),
        "dq_cmd": recorder.dq_cmd,
        "ddq": dynamics["ddq"],
        "tau": dynamics["tau"],
        "friction": dynamics["friction"],
        "bristle": dynamics["bristle"],
        "ee_position": recorder.ee_position,
        "ee_orientation": Rotation.from_matrix(ee_rotation).as_quat(),
        "base_position": q_series[:, :3].copy(),
        "base_orientation": q_series[:, 3:7].copy(),
        "base_velocity": v_series[:, :6].copy(),
        "base_acceleration": dynamics["base_acceleration"],
        "status": STATUS_NAMES[recorder.status],
        "optimised": window_mask(t, scenario.window, scenario.control_period),
        "task_residual": recorder.residual,
        "tracking_error_position": np.linalg.norm(desired_position - recorder.ee_position, axis=1),
        "tracking_error_orientation": Rotation.from_matrix(desired_rotation @ np.swapaxes(ee_rotation, 1, 2)).magnitude(),
        "solve_time_us": recorder.solve_us,
        "forced_in_band": forced.astype(float),  # series are float, bool or str (counts are exact in a float)
        "limited": recorder.limited,
        "limit_scale": recorder.limit_scale,
        "twist": recorder.twist,
        "dq_now": recorder.dq_now,
        "window_weight": weights,
    }


def compare(
    model: FreeFloatingModel,
    scenario: Scenario,
    resolvers: Iterable,
    *,
    progress: Callable[[float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    limits: JointLimits | None = None,
) -> list[SimulationResult]:
    """The same scenario with each resolver, in order; ``progress`` spans all the runs."""
    resolvers = list(resolvers)
    results = []
    for i, resolver in enumerate(resolvers):
        def scaled(fraction, i=i):
            if progress is not None:
                progress((i + fraction) / len(resolvers))

        results.append(simulate(model, scenario, resolver, progress=scaled, should_stop=should_stop, limits=limits))
    return results
