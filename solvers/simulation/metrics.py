"""The per-run summary: stable metric names, each recomputable from the returned series.

Samples are ``t_k = k h`` (k = 0..N). "In the window" means t1 <= t_k <= t2; a *step* is a pair of
consecutive samples (k-1, k) with both in the window. Unless named otherwise, metrics use the window:

* ``low_speed_fraction``: share of (joint, sample) pairs with |theta_dot_i| < v_s,i (1 - 1e-6)
  (the tolerance keeps solutions sitting exactly on the floor from counting as crawling). v_s,i is
  joint i's own floor: the scenario's one v_s, or its per-joint value (m/s for a prismatic joint),
  here and in every metric below that names v_s.
* ``low_speed_time_s``: per joint, that sample count times h, s.
* ``velocity_jumps``: steps with any |delta theta_dot_i| > threshold; ``peak_joint_acceleration``:
  max over steps and joints of |delta theta_dot_i| / h, rad/s^2.
* ``sign_changes``: per joint, steps where theta_dot_i changes sign (product < 0).
* ``peak_dq`` (rad/s), ``peak_tau`` (N m): per joint, max |.| over window samples.
* ``torque_total_variation``: per joint, sum over steps of |delta tau_i|, N m (the jitter of Fig. 3/4).
* ``max_task_residual``: max ||J theta_dot - x_dot_cmd|| over window samples.
* ``band_free_infeasible_fraction``: share of window samples at which no theta_dot meets the
  commanded task with every joint clear of the band, v_s <= |theta_dot_i| <= theta_dot_max,i
  (series ``forced_in_band`` > 0; :mod:`solvers.band`, exact for a 1-D null space). It is the
  floor at this run's states: at those samples some joint is in the band whatever theta_dot is
  chosen there.
* ``low_speed_fraction_floor``: the least ``low_speed_fraction`` a choice of theta_dot at each of
  this run's own states could have had: sum over window samples of ``forced_in_band`` (the fewest
  joints that must be in the band there), over (joints x samples). It holds for these states
  only: another null-space motion reaches other states (other J*, tasks and limits), with other
  floors, and can spend less time in the band (:mod:`solvers.planning`).

Tracking and servo metrics (both plants; in the window). Joint rates ``dq`` are the *measured*
ones (on the kinematic plant, the command itself), ``dq_cmd`` the resolver's:

* ``ee_position_error_rms``, ``ee_position_error_max`` (m) and ``ee_orientation_error_rms``,
  ``ee_orientation_error_max`` (rad): the measured end-effector pose against the path, from the
  ``tracking_error_position`` / ``tracking_error_orientation`` series.
* ``joint_velocity_error_rms``: rms over (joint, sample) of dq - dq_cmd at the same sample (the
  rate the servo measures against the command it is given), rad/s; 0 on the kinematic plant.
* ``stick_events``: runs of consecutive window samples, lasting >= 50 ms (run length = samples x h),
  in which a joint's measured |dq_i| < v_s / 10 while it is commanded |dq_cmd_i| >= v_s (1 - 1e-6)
  both over the period ending at the sample (dq_cmd at k - 1, the command the servo was tracking)
  and at the sample (so a command that only now leaves the band, which no servo follows at once,
  does not count); ``stuck_time_s``: per joint, the total length of those runs, s. Sampling at the
  control rate, a run of one sample lasts h.
* ``peak_motor_torque``: max |tau_i| over joints and samples, N m; ``motor_torque_total_variation``:
  sum over joints and steps of |delta tau_i|, N m; ``torque_saturation_time_s``: per joint, samples
  with |tau_i| >= tau_max,i (1 - 1e-9) times h, s (on the kinematic plant: where the motion would
  need more than the servo's limit).

Over the whole run: ``final_position_error`` (m) and ``final_orientation_error`` (rad) of the last
sample against the goal, ``base_rotation`` (max geodesic angle of the base from its initial
attitude, rad), ``statuses`` (counts of ok/degraded/failed), ``solve_time_us`` (p50/p99 of the
resolve calls), ``wall_time_s`` (the whole simulate call), ``limit_time_s`` (per joint, the
number of samples at which a joint limit changed that joint's command, times h, s) and
``goal_reached`` (final position error <= ``goal_position_tolerance`` and, for the pose task,
final orientation error <= ``goal_orientation_tolerance``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..resolvers.base import FLOOR_TOLERANCE, Status
from .trajectory import orientation_distance

METRIC_NAMES = (
    "low_speed_fraction", "low_speed_time_s", "velocity_jumps", "peak_joint_acceleration", "sign_changes",
    "peak_dq", "peak_tau", "torque_total_variation", "max_task_residual", "band_free_infeasible_fraction",
    "low_speed_fraction_floor", "final_position_error",
    "final_orientation_error", "base_rotation", "statuses", "solve_time_us", "wall_time_s",
    "ee_position_error_rms", "ee_position_error_max", "ee_orientation_error_rms", "ee_orientation_error_max",
    "joint_velocity_error_rms", "stick_events", "stuck_time_s", "peak_motor_torque", "motor_torque_total_variation",
    "torque_saturation_time_s", "limit_time_s",
    "goal_reached",
)
#: Shortest stick interval, s.
STICK_MIN_DURATION = 0.05
#: A joint counts as stuck below this fraction of v_s.
STICK_SPEED_FRACTION = 0.1


def window_mask(t: np.ndarray, window, period: float) -> np.ndarray:
    """Samples with t1 <= t_k <= t2 (to a 1e-9 h tolerance, so 3.0 s at h = 0.1 s is inside)."""
    slack = 1e-9 * period
    return (t >= window[0] - slack) & (t <= window[1] + slack)


def summarize(series: dict[str, np.ndarray], scenario, goal_position, goal_rotation, wall_time_s: float) -> dict[str, Any]:
    """The summary dict of one run from its series (see the module docstring for definitions)."""
    h = scenario.control_period
    inside = window_mask(series["t"], scenario.window, h)
    steps = inside[1:] & inside[:-1]
    dq, tau = series["dq"], series["tau"]
    floor = scenario.joint_stribeck_velocity(dq.shape[1]) * (1.0 - FLOOR_TOLERANCE)  # each joint's own v_s
    slow = np.abs(dq[inside]) < floor
    delta_dq = np.diff(dq, axis=0)[steps]
    delta_tau = np.diff(tau, axis=0)[steps]
    signs = (dq[1:] * dq[:-1] < 0.0)[steps]
    joints = dq.shape[1]
    forced = series["forced_in_band"][inside]

    base = Rotation.from_quat(series["base_orientation"])
    base_angle = (base[0].inv() * base).magnitude().max()
    ee_final = Rotation.from_quat(series["ee_orientation"][-1]).as_matrix()
    statuses = {s.value: int(np.count_nonzero(series["status"] == s.value)) for s in Status}
    solve = series["solve_time_us"]

    def per_joint_max(values):
        return [float(v) for v in (np.abs(values).max(axis=0) if len(values) else np.zeros(joints))]

    final_position_error = float(np.linalg.norm(series["ee_position"][-1] - goal_position))
    final_orientation_error = orientation_distance(goal_rotation, ee_final)
    return {
        "low_speed_fraction": float(slow.mean()) if slow.size else 0.0,
        "low_speed_time_s": [float(c * h) for c in slow.sum(axis=0)] if slow.size else [0.0] * joints,
        "velocity_jumps": int(np.count_nonzero((np.abs(delta_dq) > scenario.velocity_jump_threshold).any(axis=1))),
        "peak_joint_acceleration": float(np.abs(delta_dq).max() / h) if delta_dq.size else 0.0,
        "sign_changes": [int(c) for c in signs.sum(axis=0)],
        "peak_dq": per_joint_max(dq[inside]),
        "peak_tau": per_joint_max(tau[inside]),
        "torque_total_variation": [float(v) for v in np.abs(delta_tau).sum(axis=0)],
        "max_task_residual": float(series["task_residual"][inside].max()) if inside.any() else 0.0,
        "band_free_infeasible_fraction": float(np.mean(forced > 0)) if forced.size else 0.0,
        "low_speed_fraction_floor": float(forced.sum() / (forced.size * joints)) if forced.size else 0.0,
        "final_position_error": final_position_error,
        "final_orientation_error": final_orientation_error,
        "base_rotation": float(base_angle),
        "statuses": statuses,
        "solve_time_us": {"p50": float(np.percentile(solve, 50)), "p99": float(np.percentile(solve, 99))},
        "wall_time_s": float(wall_time_s),
        "limit_time_s": [float(c * h) for c in series["limited"].sum(axis=0)],
        "goal_reached": bool(final_position_error <= scenario.goal_position_tolerance
                             and (scenario.task == "position"  # the orientation is left free
                                  or final_orientation_error <= scenario.goal_orientation_tolerance)),
        **tracking_metrics(series, scenario, inside, steps),
    }


def tracking_metrics(series: dict[str, np.ndarray], scenario, inside: np.ndarray, steps: np.ndarray) -> dict[str, Any]:
    """The tracking, stick and motor-torque metrics (module docstring) over the window."""
    h = scenario.control_period
    dq, dq_cmd, tau = series["dq"][inside], series["dq_cmd"][inside], series["tau"]
    joints = series["dq"].shape[1]
    position, orientation = series["tracking_error_position"][inside], series["tracking_error_orientation"][inside]
    v_s = scenario.joint_stribeck_velocity(joints)  # each joint's own floor
    commanded = np.abs(series["dq_cmd"]) >= v_s * (1.0 - FLOOR_TOLERANCE)
    held = np.zeros_like(commanded)
    held[1:] = commanded[:-1]  # the command in force over the period that ends at sample k
    stuck = (np.abs(dq) < STICK_SPEED_FRACTION * v_s) & (commanded & held)[inside]
    events, stuck_time = 0, []
    for joint in range(joints):
        runs = _run_lengths(stuck[:, joint]) * h
        long_runs = runs[runs >= STICK_MIN_DURATION * (1.0 - 1e-9)]
        events += len(long_runs)
        stuck_time.append(float(long_runs.sum()))
    limit = scenario.servo.torque_limits(joints) * (1.0 - 1e-9)
    window_tau = tau[inside]

    def rms(values):
        return float(np.sqrt(np.mean(np.square(values)))) if values.size else 0.0

    def peak(values):
        return float(np.abs(values).max()) if values.size else 0.0

    return {
        "ee_position_error_rms": rms(position),
        "ee_position_error_max": peak(position),
        "ee_orientation_error_rms": rms(orientation),
        "ee_orientation_error_max": peak(orientation),
        "joint_velocity_error_rms": rms(dq - dq_cmd),
        "stick_events": int(events),
        "stuck_time_s": stuck_time,
        "peak_motor_torque": peak(window_tau),
        "motor_torque_total_variation": float(np.abs(np.diff(tau, axis=0)[steps]).sum()),
        "torque_saturation_time_s": [float(c * h) for c in (np.abs(window_tau) >= limit).sum(axis=0)],
    }


def _run_lengths(flags: np.ndarray) -> np.ndarray:
    """Lengths (in samples) of the runs of consecutive true values in a 1-D boolean array."""
    padded = np.concatenate([[False], flags, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return edges[1::2] - edges[::2]
