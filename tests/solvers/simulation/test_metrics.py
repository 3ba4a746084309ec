"""Every summary metric, recomputed here from the returned series by its written definition."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solvers.resolvers import make_resolver
from solvers.simulation import METRIC_NAMES, FrictionParameters, Scenario, simulate


def recompute(result):
    """The definitions of solvers/simulation/metrics.py, written out with explicit loops."""
    s, sc = result.series, result.scenario
    h, (t1, t2) = sc.control_period, sc.window
    inside = [t1 - 1e-9 * h <= t <= t2 + 1e-9 * h for t in s["t"]]
    idx = [k for k, w in enumerate(inside) if w]
    steps = [k for k in range(1, len(inside)) if inside[k] and inside[k - 1]]
    n = s["dq"].shape[1]
    floor = sc.stribeck_velocity * (1 - 1e-6)
    slow = [[abs(s["dq"][k, i]) < floor for i in range(n)] for k in idx]
    jumps = sum(any(abs(s["dq"][k, i] - s["dq"][k - 1, i]) > sc.velocity_jump_threshold for i in range(n)) for k in steps)
    yaw_pitch_roll = sc.target_pose[5], sc.target_pose[4], sc.target_pose[3]
    goal = Rotation.from_euler("ZYX", yaw_pitch_roll)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    final = Rotation.from_quat(s["ee_orientation"][-1])
    base0 = s["base_orientation"][0]
    return {
        "low_speed_fraction": sum(map(sum, slow)) / (len(idx) * n),
        "low_speed_time_s": [h * sum(row[i] for row in slow) for i in range(n)],
        "velocity_jumps": jumps,
        "peak_joint_acceleration": max(abs(s["dq"][k, i] - s["dq"][k - 1, i]) / h for k in steps for i in range(n)),
        "sign_changes": [sum(s["dq"][k, i] * s["dq"][k - 1, i] < 0 for k in steps) for i in range(n)],
        "peak_dq": [max(abs(s["dq"][k, i]) for k in idx) for i in range(n)],
        "peak_tau": [max(abs(s["tau"][k, i]) for k in idx) for i in range(n)],
        "torque_total_variation": [sum(abs(s["tau"][k, i] - s["tau"][k - 1, i]) for k in steps) for i in range(n)],
        "max_task_residual": max(s["task_residual"][k] for k in idx),
        "band_free_infeasible_fraction": sum(s["forced_in_band"][k] > 0 for k in idx) / len(idx),
        "low_speed_fraction_floor": sum(s["forced_in_band"][k] for k in idx) / (len(idx) * n),
        "final_position_error": float(np.linalg.norm(s["ee_position"][-1] - np.array(sc.target_pose[:3]))),
        "final_orientation_error": (goal.inv() * final).magnitude(),
        "base_rotation": max(2 * np.arccos(min(1.0, abs(float(np.dot(base0, q))))) for q in s["base_orientation"]),
        "statuses": {st: int(sum(v == st for v in s["status"])) for st in ("ok", "degraded", "failed")},
        "solve_time_us": {"p50": float(np.median(s["solve_time_us"])), "p99": float(np.percentile(s["solve_time_us"], 99))},
        **recompute_tracking(result, idx, steps),
    }


def recompute_tracking(result, idx, steps):
    """The tracking, stick and motor-torque metrics, by their written definitions."""
    s, sc = result.series, result.scenario
    h, n, v_s = sc.control_period, s["dq"].shape[1], sc.stribeck_velocity
    limit = sc.servo.torque_limits(n)
    events, stuck_time = 0, [0.0] * n
    for i in range(n):
        run = 0
        for k in idx + [None]:  # None closes the last run
            stuck = k is not None and k > 0 and abs(s["dq"][k, i]) < v_s / 10 and all(
                abs(s["dq_cmd"][j, i]) >= v_s * (1 - 1e-6) for j in (k - 1, k))
            if stuck:
                run += 1
                continue
            if run and run * h >= 0.05 - 1e-12:
                events += 1
                stuck_time[i] += run * h
            run = 0
    errors = [s["dq"][k, i] - s["dq_cmd"][k, i] for k in idx for i in range(n)]
    position = [s["tracking_error_position"][k] for k in idx]
    orientation = [s["tracking_error_orientation"][k] for k in idx]
    return {
        "ee_position_error_rms": float(np.sqrt(np.mean(np.square(position)))),
        "ee_position_error_max": max(position),
        "ee_orientation_error_rms": float(np.sqrt(np.mean(np.square(orientation)))),
        "ee_orientation_error_max": max(orientation),
        "joint_velocity_error_rms": float(np.sqrt(np.mean(np.square(errors)))),
        "stick_events": events,
        "stuck_time_s": stuck_time,
        "peak_motor_torque": max(abs(s["tau"][k, i]) for k in idx for i in range(n)),
        "motor_torque_total_variation": sum(abs(s["tau"][k, i] - s["tau"][k - 1, i]) for k in steps for i in range(n)),
        "torque_saturation_time_s": [h * sum(abs(s["tau"][k, i]) >= limit[i] * (1 - 1e-9) for k in idx) for i in range(n)],
    }


@pytest.fixture(scope="module")
def jittery_run(paper_model):
    """Paper friction (random bristles) and a window off the sample grid: non-trivial torques."""
    scenario = Scenario(duration=12.0, window=(1.05, 10.95), friction=FrictionParameters(mode="paper"), seed=11)
    return simulate(paper_model, scenario, make_resolver("gpm"))


@pytest.fixture(scope="module")
def servo_run(paper_model):
    """The servo plant with stick events and saturation: qp, a low torque limit, a window off the grid."""
    scenario = Scenario().with_changes(plant="servo", duration=12.0, window=(1.05, 10.95), servo={"torque_limit": 20.0})
    return simulate(paper_model, scenario, make_resolver("qp"))


def check_against_series(result):
    summary = result.summary
    assert set(summary) == set(METRIC_NAMES)
    for key, expected in recompute(result).items():
        value = summary[key]
        if isinstance(expected, dict):
            assert value == pytest.approx(expected, rel=1e-9, abs=1e-12), key
        else:
            assert np.allclose(value, expected, rtol=1e-9, atol=1e-12), key
    assert summary["wall_time_s"] > 0
    json.dumps(summary, allow_nan=False)  # JSON-able, finite numbers only


def test_summary_matches_series_pinv(default_runs):
    check_against_series(default_runs["pinv"])


def test_summary_matches_series_gpm(default_runs):
    check_against_series(default_runs["gpm"])


def test_summary_matches_series_with_paper_friction(jittery_run):
    check_against_series(jittery_run)
    summary = jittery_run.summary
    assert summary["velocity_jumps"] > 0 and sum(summary["torque_total_variation"]) > 0


def test_summary_matches_series_servo(servo_run):
    check_against_series(servo_run)
    summary = servo_run.summary
    assert summary["stick_events"] > 0 and sum(summary["torque_saturation_time_s"]) > 0
    assert summary["joint_velocity_error_rms"] > 0


def test_floor_tolerance_counts_solutions_on_the_floor_as_not_crawling(default_runs):
    """A joint exactly at v_s (as QP solutions are) is not below it; just under the tolerance it is."""
    from solvers.simulation.metrics import summarize
    from solvers.simulation.trajectory import goal_rotation

    result = default_runs["pinv"]
    sc = result.scenario
    series = dict(result.series)
    dq = np.full_like(series["dq"], sc.stribeck_velocity)
    dq[:, 0] *= 1 - 1e-5  # clearly below the floor on joint 1 only
    series["dq"] = dq
    summary = summarize(series, sc, np.array(sc.target_pose[:3]), goal_rotation(sc.target_pose[3:], "rpy"), 1.0)
    assert summary["low_speed_fraction"] == pytest.approx(1 / 7)


def test_per_joint_floors_count_each_joint_against_its_own(default_runs):
    """Every joint measured at rest and commanded at 0.01 rad/s over the whole run; joint 1's own
    floor is 0.02 rad/s, the others' 0.005. Joint 1's command is then inside its band: it is not a
    stick (it is not commanded out of it), the other six are, one run each from t1 to t2; every
    joint is below its floor at every sample."""
    from solvers.simulation.metrics import summarize
    from solvers.simulation.trajectory import goal_rotation

    result = default_runs["pinv"]
    sc = result.scenario.with_changes(stribeck_velocity=(0.02,) + (0.005,) * 6)
    series = dict(result.series)
    series["dq"] = np.zeros_like(series["dq"])
    series["dq_cmd"] = np.full_like(series["dq"], 0.01)
    summary = summarize(series, sc, np.array(sc.target_pose[:3]), goal_rotation(sc.target_pose[3:], "rpy"), 1.0)
    window = sc.window[1] - sc.window[0] + sc.control_period  # samples t1..t2, each lasting h
    assert summary["stick_events"] == 6
    assert summary["stuck_time_s"] == pytest.approx([0.0] + [window] * 6)
    assert summary["low_speed_fraction"] == 1.0
