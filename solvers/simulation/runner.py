"""Run a scenario with a resolver: the control loop over a plant (:mod:`.plants`).

Each control sample ``t_k = k h`` (k = 0..N):

1. the plant's *measured* state: configuration q_k (base pose included) and joint rates;
2. kinematics at q_k: end-effector pose, J* (eq. 4) and J_bm;
3. commanded twist from the path plus CLIK on the measured pose (:mod:`.trajectory`);
4. ``theta_dot_cmd,k = resolve(resolver, J, x_dot_cmd, theta_dot_now, v_s, optimise=t_k in [t1, t2],
   bounds=...)`` with theta_dot_now the measured rate (or, ``servo.dq_now = "command"``, the previous
   command) and the bounds the robot's joint limits at the measured ``q_k`` over one period
   (:mod:`solvers.limits`): every command passes the same safety layer as a /v1/resolve answer;
5. the plant records the sample and moves over [t_k, t_k+1] under the command: exactly at the
   commanded rate (``kinematic``), or through its dynamics, friction and joint servo (``servo``).

Torques, friction and accelerations per sample come from the plant at the end (:meth:`Plant.series`).
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass, replace
from typing import Any, Callable, Iterable

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ..band import fewest_in_band_series
from ..limits import velocity_bounds
from ..model import FreeFloatingModel
from ..robot import JointLimits
from ..resolvers.base import FLOOR_TOLERANCE, resolve
from .metrics import summarize, window_mask
from .plants import make_plant
from .scenario import Scenario, ScenarioError
from .trajectory import StraightLinePath, goal_rotation

#: progress callbacks per run, at most (about every 1 %).
PROGRESS_UPDATES = 100


class SimulationCancelled(Exception):
    """``should_stop()`` returned true; ``step`` is the control step at which the run stopped."""

    def __init__(self, step: int, steps: int):
        super().__init__(f"simulation cancelled at step {step} of {steps}")
        self.step = step
        self.steps = steps


@dataclass(frozen=True)
class SimulationResult:
    """One run: the summary metrics (:mod:`.metrics`) and the sampled series.

    ``series`` maps names to numpy arrays with one row per sample: ``t`` (s), ``q``, ``dq``, ``ddq``
    (measured: rad, rad/s, rad/s^2), ``dq_cmd`` (the resolver's command, rad/s), ``tau`` (motor) and
    ``friction`` (N m), ``bristle`` (LuGre z, rad),
    ``ee_position`` (m), ``ee_orientation`` and ``base_orientation`` (quaternions xyzw),
    ``base_position`` (m), ``base_velocity`` ([v; omega] in the base frame), ``base_acceleration``,
    ``status`` (str), ``optimised`` (bool: inside [t1, t2]), ``task_residual``,
    ``tracking_error_position`` (m), ``tracking_error_orientation`` (rad), ``solve_time_us``,
    ``limited`` (bool per joint: a joint limit changed that joint's command) and ``limit_scale``
    (the safety layer's factor, 1 when it did not act).
    """

    resolver: str
    scenario: Scenario
    summary: dict[str, Any]
    series: dict[str, np.ndarray]
    joint_names: tuple[str, ...] = ()
    #: 'revolute' or 'prismatic' per joint: a prismatic joint's q, dq, peak_dq and v_s are in m, m/s
    joint_types: tuple[str, ...] = ()

    @property
    def joint_units(self) -> tuple[str, ...]:
        """The unit of each joint's velocity quantities (dq, dq_cmd, peak_dq, v_s): 'rad/s', or
        'm/s' for a prismatic joint (:data:`JOINT_VELOCITY_UNITS`)."""
        return tuple(JOINT_VELOCITY_UNITS[kind] for kind in self.joint_types)

    def decimate(self, max_points: int) -> "SimulationResult":
        """A copy whose series keep about ``max_points`` evenly strided samples, always the last one.

        The summary is unchanged (it was computed from the full series).
        """
        samples = len(self.series["t"])
        if max_points < 2:
            raise ValueError("max_points: must be >= 2")
        if samples <= max_points:
            return self
        stride = int(np.ceil((samples - 1) / (max_points - 1)))
        index = np.arange(0, samples, stride)
        if index[-1] != samples - 1:
            index = np.append(index, samples - 1)
        return replace(self, series={k: v[index] for k, v in self.series.items()})

    def to_json_dict(self, max_points: int | None = None) -> dict[str, Any]:
        """Resolver, scenario, summary and series as JSON-able lists (optionally decimated)."""
        result = self.decimate(max_points) if max_points else self
        return {
            "resolver": self.resolver,
            "scenario": self.scenario.to_dict(),
            "joint_names": list(self.joint_names),
            "joint_types": list(self.joint_types),
            "joint_units": list(self.joint_units),
            "summary": self.summary,
            "series": {k: v.tolist() for k, v in result.series.items()},
        }

    def csv_columns(self) -> tuple[list[str], np.ndarray]:
        """Header and rows (object array) of the CSV export: one column per scalar component.

        Column names say what and in which unit: ``t_s``, ``dq_joint1_rad_s`` (series, joint
        name, unit; ``dq_finger_m_s`` for a prismatic joint), ``ee_position_x_m``,
        ``base_velocity_wz_rad_s`` (:data:`CSV_COLUMNS`).
        """
        header, columns = [], []
        for name, values in self.series.items():
            header.extend(csv_names(name, values.shape[1] if values.ndim > 1 else None, self.joint_names,
                                    self.joint_types))
            if values.ndim == 1:
                columns.append(values.astype(object))
            else:
                columns.extend(values[:, i].astype(object) for i in range(values.shape[1]))
        return header, np.column_stack(columns)

    def to_csv(self, file) -> None:
        """Write the series as CSV to a path or a text file object."""
        header, rows = self.csv_columns()
        if isinstance(file, io.TextIOBase) or hasattr(file, "write"):
            _write_csv(file, header, rows)
        else:
            with open(file, "w", newline="") as fh:
                _write_csv(fh, header, rows)


_XYZ = ("x", "y", "z")
_QUATERNION = ("qx", "qy", "qz", "qw")
#: CSV naming of each series: (components, unit). Components "joints" are the robot's joint names,
#: a tuple names the components of a vector, None is a scalar; the unit ends the column name
#: ("rad_s" is rad/s, "rad_s2" rad/s^2, "N_m" N m; "" for no unit or one already in the name).
CSV_COLUMNS = {
    "t": (None, "s"),
    "q": ("joints", "rad"),
    "dq": ("joints", "rad_s"),
    "dq_cmd": ("joints", "rad_s"),
    "ddq": ("joints", "rad_s2"),
    "tau": ("joints", "N_m"),
    "friction": ("joints", "N_m"),
    "bristle": ("joints", "rad"),
    "ee_position": (_XYZ, "m"),
    "ee_orientation": (_QUATERNION, ""),
    "base_position": (_XYZ, "m"),
    "base_orientation": (_QUATERNION, ""),
    "base_velocity": (("vx_m_s", "vy_m_s", "vz_m_s", "wx_rad_s", "wy_rad_s", "wz_rad_s"), ""),
    "base_acceleration": (("vx_m_s2", "vy_m_s2", "vz_m_s2", "wx_rad_s2", "wy_rad_s2", "wz_rad_s2"), ""),
    "tracking_error_position": (None, "m"),
    "tracking_error_orientation": (None, "rad"),
}
#: Unit of a joint's velocity quantities by joint type (the wire's ``joint_units``).
JOINT_VELOCITY_UNITS = {"revolute": "rad/s", "prismatic": "m/s"}
#: The CSV unit of a per-joint series for a prismatic joint: lengths for angles, forces for torques.
PRISMATIC_CSV_UNITS = {"rad": "m", "rad_s": "m_s", "rad_s2": "m_s2", "N_m": "N"}


def csv_names(name: str, width: int | None, joint_names: tuple[str, ...] = (),
              joint_types: tuple[str, ...] = ()) -> list[str]:
    """The CSV column names of series ``name`` with ``width`` components (None: a scalar).

    A series not in :data:`CSV_COLUMNS` is named by its joints when it has one column per joint,
    else by component index. A per-joint column of a prismatic joint (``joint_types``) carries its
    linear unit (:data:`PRISMATIC_CSV_UNITS`): ``dq_finger_m_s``, ``tau_finger_N``.
    """
    components, unit = CSV_COLUMNS.get(name, (None, ""))
    suffix = f"_{unit}" if unit else ""
    if width is None:
        return [f"{name}{suffix}"]
    joints = joint_names if len(joint_names) == width else tuple(f"joint{i + 1}" for i in range(width))
    if components == "joints" and len(joint_types) == width:
        return [f"{name}_{joint}_{PRISMATIC_CSV_UNITS.get(unit, unit) if kind == 'prismatic' else unit}"
                for joint, kind in zip(joints, joint_types)]
    if components == "joints" or (components is None and name not in CSV_COLUMNS and width == len(joint_names)):
        components = joints
    if not isinstance(components, tuple) or len(components) != width:
        components = tuple(str(i) for i in range(width))
    return [f"{name}_{component}{suffix}" for component in components]


def _write_csv(fh, header, rows) -> None:
    writer = csv.writer(fh)
    writer.writerow(header)
    writer.writerows(rows.tolist())


def band_speed_limit(limits: JointLimits):
    """The joint speed limits the band-free floor is computed with (rad/s, per joint), or None.

    The run's velocity limits (the robot's, or a request's tighter ones); without any, a band-free
    theta_dot almost always exists (far enough along ker J every joint is fast), so the floor is
    then only what the kinematics alone force.
    """
    velocity = np.asarray(limits.velocity, dtype=float)
    return None if np.all(np.isinf(velocity)) else velocity


def window_blend(resolver) -> float:
    """Seconds over which ``resolver`` is ramped in before t1 and out after t2 (0: a switch)."""
    return float(getattr(getattr(resolver, "parameters", None), "window_blend", 0.0) or 0.0)


def blend_weights(t: np.ndarray, window, blend: float) -> np.ndarray:
    """Weight of the optimising answer at each sample: 1 in [t1, t2], ramping smoothly to 0
    over ``blend`` seconds before t1 and after t2 (smoothstep 3x^2 - 2x^3: the weight and its
    rate are continuous), 0 elsewhere. Outside the window the answer is
    ``w theta_dot_opt + (1 - w) J^+ x_dot``; both meet the task, so the blend does too.
    """
    t1, t2 = window
    slack = 1e-9 * max(blend, 1.0)
    before = np.clip((t - (t1 - blend)) / blend, 0.0, 1.0)
    after = np.clip(((t2 + blend) - t) / blend, 0.0, 1.0)
    ramp = np.minimum(before, after)
    weights = ramp * ramp * (3.0 - 2.0 * ramp)
    weights[(t >= t1 - slack) & (t <= t2 + slack)] = 1.0
    return weights


def simulate(
    model: FreeFloatingModel,
    scenario: Scenario,
    resolver,
    *,
    progress: Callable[[float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    band_limit=None,
    limits: JointLimits | None = None,
) -> SimulationResult:
    """Run ``scenario`` with ``resolver`` on ``model`` (built once by the caller, reused here).

    ``limits``: the joint limits every command is kept within (default the robot's, ``model.limits``).
    ``band_limit``: the joint speed limits (rad/s, one or per joint) of the band-free floor; None
    for the velocity limits of ``limits`` (:func:`band_speed_limit`).
    """
    started = time.perf_counter()
    n = model.dof
    if len(scenario.q0) != n:
        raise ScenarioError("q0", f"must have {n} entries (one per joint of {model.robot.name}), got {len(scenario.q0)}")
    h, steps = scenario.control_period, scenario.steps
    samples = steps + 1
    t = np.arange(samples) * h
    optimised = window_mask(t, scenario.window, h)
    position_only = scenario.task == "position"
    gain, v_s = scenario.clik_gain, scenario.stribeck_velocity

    q_full = model.configuration(scenario.q0, scenario.base_position, scenario.base_orientation)
    start = model.kinematics(q_full)
    goal_position = np.asarray(scenario.target_pose[:3])
    goal_rot = goal_rotation(scenario.target_pose[3:], scenario.orientation_convention)
    path = StraightLinePath(start.ee_position, start.ee_rotation, goal_position, goal_rot, scenario.duration)

    # The path does not depend on the motion: sample it once for the whole grid.
    desired_position, desired_rotation, path_twist = path.sample(t)
    q_series = np.empty((samples, model.model.nq))
    v_series = np.empty((samples, model.model.nv))
    ee_position = np.empty((samples, 3))
    ee_rotation = np.empty((samples, 3, 3))
    residual = np.empty(samples)
    solve_us = np.empty(samples)
    task_rows = 3 if position_only else 6
    jacobians = np.empty((samples, task_rows, n))  # each step's task, for the band-free floor
    twists = np.empty((samples, task_rows))
    status = [""] * samples
    limited = np.zeros((samples, n), dtype=bool)
    limit_scale = np.ones(samples)
    limits, position_gain = (model.limits if limits is None else limits), scenario.position_limit_gain
    # Lists of row views: indexing them in the hot loop creates no new view object per access.
    desired_p, desired_r, feed_forward = list(desired_position), list(desired_rotation), list(path_twist)
    q_rows, v_rows, p_rows, r_rows = list(q_series), list(v_series), list(ee_position), list(ee_rotation)
    flags = optimised.tolist()
    blend = window_blend(resolver)
    # a resolver that looks ahead (the qp's preview policy) keeps its own state for this run
    path_preview = getattr(resolver, "path_preview", None)
    preview = path_preview() if callable(path_preview) else None
    weights = blend_weights(t, scenario.window, blend).tolist() if blend > 0.0 else flags
    command_series = np.empty((samples, n))
    command_rows = list(command_series)
    plant = make_plant(model, scenario)
    plant.start(q_full)
    measured_dq_now = scenario.servo.dq_now == "measured"
    dq = np.zeros(n)
    report_every = max(1, samples // PROGRESS_UPDATES)
    log3, step_kinematics = pin.log3, model.step_kinematics

    for k in range(samples):
        if should_stop is not None and should_stop():
            raise SimulationCancelled(k, steps)
        q_full = plant.q_full
        if k == 0:
            position, rotation, jacobian, base_jacobian = (
                start.ee_position, start.ee_rotation, start.generalized_jacobian, start.base_jacobian
            )
        else:  # the lean per-step variant of kinematics(): pose, J*, J_bm only (eqs. 2-4)
            position, rotation, jacobian, base_jacobian = step_kinematics(q_full)
        # CLIK: x_dot_cmd = x_dot + K e, e = [p_d - p; log(R_d R^T)] (trajectory.pose_error, inlined)
        twist = np.empty(6)  # fresh each step: a resolver may keep a reference to its task
        twist[:3] = desired_p[k] - position
        twist[3:] = log3(desired_r[k] @ rotation.T)
        twist *= gain
        twist += feed_forward[k]
        if position_only:
            jacobian, twist = jacobian[:3], twist[:3]
        jacobians[k] = jacobian
        twists[k] = twist
        dq_now = plant.dq if measured_dq_now else dq
        weight = weights[k]
        bounds = velocity_bounds(limits, q_full[7:], h, position_gain)  # q_full: [base (7), theta (n)]
        result = resolve(resolver, jacobian, twist, dq_now, v_s, optimise=weight > 0.0, period=h, bounds=bounds,
                         preview=preview)
        diagnostics = result.diagnostics
        residual[k], solve_us[k], status[k] = diagnostics.task_residual, diagnostics.solve_time_us, result.status.value
        if diagnostics.limited_joints:
            limited[k, list(diagnostics.limited_joints)] = True
            limit_scale[k] = diagnostics.limit_scale
        if 0.0 < weight < 1.0:  # ramping in or out: blend with the plain pinv answer
            # both answers are within the joint limits' box, and so is any blend of them (a box is convex)
            plain = resolve(resolver, jacobian, twist, dq_now, v_s, optimise=False, bounds=bounds)
            if plain.diagnostics.limited_joints:
                limited[k, list(plain.diagnostics.limited_joints)] = True
                limit_scale[k] = min(limit_scale[k], plain.diagnostics.limit_scale)
            dq = weight * result.dq + (1.0 - weight) * plain.dq
            residual[k] = float(np.linalg.norm(jacobian @ dq - twist))
            solve_us[k] += plain.diagnostics.solve_time_us
        else:
            dq = result.dq
        v_rows[k][:] = plant.sample(k, dq, base_jacobian)
        command_rows[k][:] = dq
        q_rows[k][:] = q_full
        p_rows[k][:] = position
        r_rows[k][:] = rotation
        if k < steps:
            plant.advance(k, dq, h)
        if progress is not None and (k % report_every == 0 or k == steps):
            progress(0.9 * (k + 1) / samples)  # the last 10 % is the plant's torques

    tracking_position = np.linalg.norm(desired_position - ee_position, axis=1)
    tracking_orientation = Rotation.from_matrix(desired_rotation @ np.swapaxes(ee_rotation, 1, 2)).magnitude()
    joint_dq = v_series[:, 6:]
    dynamics = plant.series(q_series, v_series, command_series)
    forced = fewest_in_band_series(jacobians, twists, joint_dq, scenario.joint_stribeck_velocity(n) * (1.0 - FLOOR_TOLERANCE),
                                   band_speed_limit(limits) if band_limit is None else band_limit)
    forced = forced.astype(float)  # series are float, bool or str (counts are exact in a float)
    if progress is not None:
        progress(1.0)

    series = {
        "t": t,
        "q": q_series[:, 7:].copy(),
        "dq": joint_dq.copy(),
        "dq_cmd": command_series,
        "ddq": dynamics["ddq"],
        "tau": dynamics["tau"],
        "friction": dynamics["friction"],
        "bristle": dynamics["bristle"],
        "ee_position": ee_position,
        "ee_orientation": Rotation.from_matrix(ee_rotation).as_quat(),
        "base_position": q_series[:, :3].copy(),
        "base_orientation": q_series[:, 3:7].copy(),
        "base_velocity": v_series[:, :6].copy(),
        "base_acceleration": dynamics["base_acceleration"],
        "status": np.array(status, dtype=str),
        "optimised": optimised,
        "task_residual": residual,
        "tracking_error_position": tracking_position,
        "tracking_error_orientation": tracking_orientation,
        "solve_time_us": solve_us,
        "forced_in_band": forced,
        "limited": limited,
        "limit_scale": limit_scale,
    }
    summary = summarize(series, scenario, goal_position, goal_rot, time.perf_counter() - started)
    return SimulationResult(getattr(resolver, "name", type(resolver).__name__), scenario, summary, series, model.joint_names,
                            model.robot.joint_types)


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
