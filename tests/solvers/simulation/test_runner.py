"""The control loop: tracking, momentum, the optimisation window, reproducibility, the result API."""

import io
import json

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers.resolvers import Resolution, Status, make_resolver
from solvers.simulation import FrictionParameters, Scenario, ScenarioError, SimulationCancelled, compare, simulate

SHORT = Scenario(duration=8.0, window=(1.0, 7.0))


def full_states(model, series):
    q = np.column_stack([series["base_position"], series["base_orientation"], series["q"]])
    v = np.column_stack([series["base_velocity"], series["dq"]])
    return q, v


@pytest.fixture(scope="module")
def pinv_100hz(paper_model):
    return simulate(paper_model, Scenario(control_period=0.01), make_resolver("pinv"))


def test_final_pose_error_pinv_at_100_hz(pinv_100hz):
    s = pinv_100hz.summary
    assert s["final_position_error"] <= 1e-3 and s["final_orientation_error"] <= 1e-3
    assert s["statuses"] == {"ok": 4001, "degraded": 0, "failed": 0}
    # and it really moved: 7.08 m and ~153 deg from the start
    p = pinv_100hz.series["ee_position"]
    assert np.linalg.norm(p[-1] - p[0]) == pytest.approx(7.08, abs=0.01)


def test_tracking_error_stays_small_along_the_path(pinv_100hz):
    """CLIK keeps the Euler drift bounded all along, not only at the end."""
    assert pinv_100hz.series["tracking_error_position"].max() < 5e-3
    assert pinv_100hz.series["tracking_error_orientation"].max() < 5e-3


def test_momentum_stays_zero_and_centre_of_mass_stays_put(paper_model, default_runs, pinv_100hz):
    """Zero total momentum at every sample; the CoM (inertial) drifts only by the O(h) integration error."""
    data = paper_model.model.createData()
    drifts = []
    for result in (default_runs["pinv"], pinv_100hz):
        q, v = full_states(paper_model, result.series)
        com = []
        for k in range(0, len(q), max(1, len(q) // 400)):
            hg = pin.computeCentroidalMomentum(paper_model.model, data, q[k], v[k])
            assert np.linalg.norm(hg.linear) < 1e-9 and np.linalg.norm(hg.angular) < 1e-8
            com.append(pin.centerOfMass(paper_model.model, data, q[k]).copy())
        drifts.append(np.abs(np.array(com) - com[0]).max())
    # had the base been held still, the arm alone would have moved the system CoM by ~1.9 cm
    fixed = [paper_model.configuration(default_runs["pinv"].series["q"][k]) for k in (0, -1)]
    fixed_base_shift = np.linalg.norm(pin.centerOfMass(paper_model.model, data, fixed[1])
                                      - pin.centerOfMass(paper_model.model, data, fixed[0]))
    assert fixed_base_shift > 0.01
    assert drifts[0] < 0.01 * fixed_base_shift
    assert drifts[1] < drifts[0] / 5  # first order in h: 10x smaller step, ~10x smaller drift


def test_base_really_floats(default_runs):
    s = default_runs["pinv"]
    assert s.summary["base_rotation"] > 0.05
    assert np.linalg.norm(s.series["base_position"][-1]) > 1e-3


def test_resolver_optimises_only_inside_the_window(default_runs):
    pinv, gpm = default_runs["pinv"], default_runs["gpm"]
    t = pinv.series["t"]
    before = t < 3.0 - 1e-9
    assert np.array_equal(pinv.series["dq"][before], gpm.series["dq"][before])
    inside = gpm.series["optimised"]
    assert not np.allclose(pinv.series["dq"][inside], gpm.series["dq"][inside])
    assert inside.sum() == 341 and inside[30] and not inside[29]  # t = 3.0 .. 37.0 s at 10 Hz


def test_position_task_tracks_position_only(paper_model):
    result = simulate(paper_model, Scenario(task="position"), make_resolver("gpm"))
    assert result.summary["final_position_error"] <= 1e-3
    assert result.summary["final_orientation_error"] > 1.0  # the orientation was left free
    assert result.summary["max_task_residual"] < 1e-9


def test_paper_friction_reproduces_bit_for_bit(paper_model):
    scenario = SHORT.with_changes(friction={"mode": "paper"}, seed=5)
    first = simulate(paper_model, scenario, make_resolver("pinv"))
    second = simulate(paper_model, scenario, make_resolver("pinv"))
    other = simulate(paper_model, scenario.with_changes(seed=6), make_resolver("pinv"))
    for key in ("dq", "q", "tau", "friction", "bristle", "base_orientation"):
        assert first.series[key].tobytes() == second.series[key].tobytes(), key
    assert not np.array_equal(first.series["friction"], other.series["friction"])
    # friction does not feed back into the commanded motion
    assert np.array_equal(first.series["dq"], other.series["dq"])


class NaNResolver:
    name = "nan"
    parameters = None

    def resolve(self, task):
        return Resolution(dq=np.full(task.dof, np.nan))


def test_failing_resolver_gives_failed_statuses_not_an_exception(paper_model):
    result = simulate(paper_model, Scenario(duration=2.0, window=(0.0, 2.0)), NaNResolver())
    assert result.summary["statuses"]["failed"] == 21
    assert np.all(np.isfinite(result.series["tau"])) and not result.series["dq"].any()
    json.dumps(result.summary, allow_nan=False)
    assert set(result.series["status"]) == {Status.FAILED.value}


def test_cancel_and_progress(paper_model):
    calls = []
    with pytest.raises(SimulationCancelled) as info:
        simulate(paper_model, SHORT, make_resolver("pinv"), should_stop=lambda: len(calls) >= 5,
                 progress=calls.append)
    assert info.value.step > 0
    fractions = []
    simulate(paper_model, SHORT, make_resolver("pinv"), progress=fractions.append)
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and 10 <= len(fractions) <= 110


def test_compare_keeps_order_and_scenario(paper_model):
    results = compare(paper_model, SHORT, [make_resolver("gpm"), make_resolver("pinv")])
    assert [r.resolver for r in results] == ["gpm", "pinv"]
    assert all(r.scenario is SHORT for r in results)


def test_decimate_json_and_csv(default_runs):
    result = default_runs["gpm"]
    small = result.decimate(50)
    t = small.series["t"]
    assert len(t) <= 51 and t[0] == 0.0 and t[-1] == 40.0
    assert small.summary is result.summary
    payload = json.loads(json.dumps(result.to_json_dict(max_points=20), allow_nan=False))
    assert payload["resolver"] == "gpm" and payload["scenario"]["duration"] == 40.0
    assert len(payload["series"]["dq"]) <= 21 and len(payload["series"]["dq"][0]) == 7
    buffer = io.StringIO()
    small.to_csv(buffer)
    lines = buffer.getvalue().splitlines()
    header = lines[0].split(",")
    assert len(lines) == len(t) + 1 and "tau_joint7_N_m" in header and "status" in header
    assert len(header) == len(set(header))  # every column named once
    row = dict(zip(header, lines[-1].split(",")))
    assert float(row["t_s"]) == 40.0 and float(row["dq_joint4_rad_s"]) == small.series["dq"][-1, 3]
    assert float(row["base_velocity_wz_rad_s"]) == small.series["base_velocity"][-1, 5]
    assert float(row["ee_orientation_qw"]) == small.series["ee_orientation"][-1, 3]


def test_no_friction_torques_are_pure_dynamics(paper_model):
    with_friction = simulate(paper_model, SHORT, make_resolver("pinv"))
    without = simulate(paper_model, SHORT.with_changes(friction=FrictionParameters(mode="none")), make_resolver("pinv"))
    assert not without.series["friction"].any()
    assert np.allclose(with_friction.series["tau"] - with_friction.series["friction"], without.series["tau"], atol=1e-9)


@pytest.fixture(scope="module")
def qp_run(paper_model):
    return simulate(paper_model, Scenario(), make_resolver("qp"))


def test_every_resolver_plugs_in_and_tracks_the_task(default_runs, qp_run):
    for result in (default_runs["pinv"], default_runs["gpm"], qp_run):
        s = result.summary
        assert s["final_position_error"] <= 1e-3 and s["final_orientation_error"] <= 1e-3, result.resolver
        assert s["max_task_residual"] < 1e-6 and s["statuses"]["failed"] == 0, result.resolver
        json.dumps(s, allow_nan=False)


def test_optimising_resolvers_lower_the_time_below_stribeck(default_runs, qp_run):
    """What the optimising resolvers are for, on the default scenario: fewer (joint, sample) pairs below
    v_s than pinv (a property of the resolvers, measured here)."""
    baseline = default_runs["pinv"].summary["low_speed_fraction"]
    assert baseline > 0.1  # pinv really crawls: ~19 % of (joint, sample) pairs
    assert default_runs["gpm"].summary["low_speed_fraction"] < baseline
    assert qp_run.summary["low_speed_fraction"] < baseline


RESOLVERS = {name: make_resolver(name) for name in ("pinv", "gpm", "qp")}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    steps=st.integers(1, 25), period=st.sampled_from([1e-5, 1e-3, 0.1, 2.0]),
    window=st.tuples(st.floats(0, 1), st.floats(0, 1)), q0=st.lists(st.floats(-1e3, 1e3), min_size=7, max_size=7),
    target=st.lists(st.floats(-1e4, 1e4), min_size=6, max_size=6), base=st.lists(st.floats(-1e4, 1e4), min_size=3, max_size=3),
    attitude=st.lists(st.floats(-1, 1), min_size=4, max_size=4), convention=st.sampled_from(["rpy", "rotvec"]),
    task=st.sampled_from(["pose", "position"]), gain=st.floats(0, 1.99), v_s=st.floats(1e-6, 10),
    mode=st.sampled_from(["lugre", "paper", "none"]), resolver=st.sampled_from(sorted(RESOLVERS)),
    friction=st.dictionaries(st.sampled_from(["sigma0", "sigma1", "sigma2", "coulomb", "stiction"]),
                             st.floats(1e-9, 1e12), max_size=3),
)
def test_any_accepted_scenario_gives_finite_results(paper_model, steps, period, window, q0, target, base, attitude,
                                                    convention, task, gain, v_s, mode, resolver, friction):
    """Whatever validation accepts runs to the end with finite series and a JSON-able summary."""
    duration = steps * period
    try:
        scenario = Scenario(
            duration=duration, control_period=period, window=(min(window) * duration, max(window) * duration),
            q0=tuple(q0), target_pose=tuple(target), base_position=tuple(base), base_orientation=tuple(attitude),
            orientation_convention=convention, task=task, clik_gain=gain / period, stribeck_velocity=v_s,
        ).with_changes(friction=dict(friction, mode=mode))
    except ScenarioError as exc:
        assert exc.field and str(exc).startswith(exc.field)
        return
    result = simulate(paper_model, scenario, RESOLVERS[resolver])
    json.dumps(result.summary, allow_nan=False)
    for key, values in result.series.items():
        assert values.dtype.kind in "fbU" and (values.dtype.kind != "f" or np.all(np.isfinite(values))), key
