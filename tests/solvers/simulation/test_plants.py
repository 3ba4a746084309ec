"""The servo plant against physics: momentum, energy, the full ABA, LuGre stick-slip, the kinematic limit."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from solvers import _native
from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, ScenarioError, simulate
from solvers.simulation.dynamics import orbital_dynamics
from solvers.simulation.plants import KinematicPlant, ServoPlant, make_plant


@pytest.fixture(scope="module")
def model():
    return FreeFloatingModel()


@pytest.fixture(scope="module")
def servo_run(model):
    """The paper's 40 s manoeuvre on the servo plant, pinv, LuGre friction, 0.1 s control."""
    return simulate(model, Scenario(plant="servo"), make_resolver("pinv"))


def _full_states(result):
    series = result.series
    q_full = np.hstack([series["base_position"], series["base_orientation"], series["q"]])
    v_full = np.hstack([series["base_velocity"], series["dq"]])
    return q_full, v_full


def test_make_plant_selects_by_name(model):
    assert isinstance(make_plant(model, Scenario()), KinematicPlant)
    assert isinstance(make_plant(model, Scenario(plant="servo")), ServoPlant)


def test_momentum_stays_zero_over_40_s(model, servo_run):
    """Total linear and angular momentum (Pinocchio's centroidal momentum, inertial axes, from the
    series alone) stay at their initial zero, relative to the peak joint-space momentum."""
    q_full, v_full = _full_states(servo_run)
    data = model.model.createData()
    momentum, joint_momentum = [], []
    for q, v in zip(q_full, v_full):
        momentum.append(np.array(pin.computeCentroidalMomentum(model.model, data, q, v).vector))
        mass = pin.crba(model.model, data, q)
        joint_momentum.append(np.linalg.norm(mass[6:, 6:] @ v[6:]))
    drift = np.abs(np.array(momentum)).max()
    assert max(joint_momentum) > 1.0  # the arm really moves: ~N m s of joint momentum
    assert drift <= 1e-6 * max(joint_momentum)


def test_joint_accelerations_match_the_full_free_floating_aba(model):
    """With friction off, the plant's theta_ddot equals Pinocchio's ABA of the whole 13-DOF system
    with an unactuated base driven by [0; tau], to the first-order error of holding M and c over
    a 0.1 ms refresh (dropping the base elimination, H* -> M_mm, is off by O(1))."""
    scenario = Scenario().with_changes(
        plant="servo", duration=4.0, window=(0.0, 4.0), friction={"mode": "none"}, servo={"inertia_refresh": 1e-4}
    )
    result = simulate(model, scenario, make_resolver("pinv"))
    q_full, v_full = _full_states(result)
    dynamics = orbital_dynamics(model)
    data = dynamics.model.createData()
    checked = 0
    for k in range(5, len(q_full), 5):
        tau = np.concatenate([np.zeros(6), result.series["tau"][k]])
        a = pin.aba(dynamics.model, data, q_full[k], v_full[k], tau)
        ddq = result.series["ddq"][k]
        assert np.allclose(a[6:], ddq, rtol=1e-2, atol=5e-3 * np.abs(ddq).max())
        checked += 1
    assert checked >= 5


def _coasting_plant(model, bandwidth, seconds, dq0):
    scenario = Scenario().with_changes(
        plant="servo", friction={"mode": "none"},
        servo={"bandwidth": bandwidth, "model_feedforward": False, "inertia_refresh": 1e-4, "torque_limit": 1e6},
    )
    plant = ServoPlant(model, scenario)
    q_full = model.configuration(scenario.q0)
    plant.start(q_full)
    plant.joints.dq = dq0
    plant.v_full = np.concatenate([model.base_jacobian(q_full) @ dq0, dq0])
    energy = [_kinetic_energy(model, plant.q_full, plant.v_full)]
    for k in range(int(round(seconds / scenario.control_period))):
        plant.advance(k, np.zeros(model.dof), scenario.control_period)
        energy.append(_kinetic_energy(model, plant.q_full, plant.v_full))
    return plant, np.array(energy)


def _kinetic_energy(model, q_full, v_full):
    return 0.5 * v_full @ pin.crba(model.model, model.model.createData(), q_full) @ v_full


def test_kinetic_energy_constant_when_coasting(model):
    """Friction off, servo torque zero: the free-floating arm coasts and its kinetic energy is constant."""
    dq0 = np.deg2rad([2.0, -1.5, 1.0, 3.0, -2.0, 4.0, 5.0])
    plant, energy = _coasting_plant(model, 0.0, 2.0, dq0)
    assert np.max(np.abs(plant.joints.tau)) == 0.0
    assert np.abs(energy - energy[0]).max() <= 1e-3 * energy[0]
    assert np.linalg.norm(plant.dq - dq0) > 1e-3 * np.linalg.norm(dq0)  # the joints exchange momentum: not a frozen state


def test_energy_balance_with_servo_braking_to_zero_command(model):
    """Friction off, zero command: the kinetic energy lost equals the work the motors absorb."""
    dq0 = np.deg2rad([2.0, -1.5, 1.0, 3.0, -2.0, 4.0, 5.0])
    plant, energy = _coasting_plant(model, 30.0, 1.0, dq0)
    assert energy[-1] < 1e-3 * energy[0]  # the servo stopped the arm
    assert plant.joints.motor_work == pytest.approx(energy[-1] - energy[0], rel=2e-3)


def _spring_pulled_joint(pull_rate, seconds=30.0, dt=1e-4):
    """The classic LuGre test (Canudas de Wit et al. 1995): a unit inertia pulled through a spring
    (k = 2) whose end moves at ``pull_rate``; friction eq. 6 with the 1995 parameters. The spring is
    the servo's integral term (stiffness K / T_i = 2, damping K = 1e-3, no feed-forward)."""
    gain = 1e-3
    joint = _native.JointServo(
        1, gain, gain / 2.0, np.array([1e6]), True, np.array([1e5]), np.array([math.sqrt(1e5)]), np.array([0.4]),
        np.array([1.0]), np.array([1.5]), 1e-3, False, False,
    )
    rows = []
    for _ in range(int(round(seconds / 0.01))):
        joint.advance(np.eye(1), np.zeros(1), np.array([pull_rate]), np.zeros(1), int(round(0.01 / dt)), dt)
        rows.append((joint.dq[0], joint.tau[0]))
    rows = np.array(rows)
    return np.arange(1, len(rows) + 1) * 0.01, rows[:, 0], rows[:, 1]


def test_lugre_stick_slip_when_pulled_slowly():
    """At 0.1 the joint sticks and slips periodically: it breaks away when the spring reaches the
    stiction torque T_s, and while stuck the spring loads at k * pull_rate."""
    t, rate, spring = _spring_pulled_joint(0.1)
    stuck = np.abs(rate) < 1e-4
    breakaways = np.flatnonzero(stuck[:-1] & ~stuck[1:])
    assert len(breakaways) >= 4
    periods = np.diff(t[breakaways])
    assert periods.std() < 0.02 * periods.mean()  # a limit cycle, not a transient
    for start, end in zip(breakaways[:-1], breakaways[1:]):
        assert spring[start:end + 5].max() == pytest.approx(1.5, rel=0.02)  # breaks away at T_s
    for start, end in zip(np.flatnonzero(~stuck[:-1] & stuck[1:])[1:], breakaways[1:]):
        loading = np.diff(spring[start + 2:end - 1]) / 0.01
        assert np.allclose(loading, 2.0 * 0.1, rtol=0.02)


def test_lugre_slides_without_sticking_when_pulled_fast():
    t, rate, _ = _spring_pulled_joint(1.0)
    after_breakaway = t > 2.0
    assert np.all(np.abs(rate[after_breakaway]) > 0.1)
    assert rate[-1] == pytest.approx(1.0, rel=0.02)


@pytest.mark.parametrize("resolver", ["pinv", "qp"])
def test_servo_without_friction_tracks_like_the_kinematic_plant(model, resolver):
    kinematic = simulate(model, Scenario().with_changes(friction={"mode": "none"}), make_resolver(resolver)).summary
    servo = simulate(model, Scenario().with_changes(plant="servo", friction={"mode": "none"}), make_resolver(resolver)).summary
    for name in ("final_position_error", "final_orientation_error"):
        assert servo[name] <= 2.0 * kinematic[name]
    assert servo["stick_events"] == 0


def test_series_carry_command_and_measurement(servo_run):
    series = servo_run.series
    assert series["dq_cmd"].shape == series["dq"].shape
    assert not np.array_equal(series["dq_cmd"], series["dq"])
    summary = servo_run.summary
    assert summary["joint_velocity_error_rms"] > 0.0
    assert len(summary["stuck_time_s"]) == 7 and len(summary["torque_saturation_time_s"]) == 7


def test_kinematic_plant_reports_zero_velocity_error_and_no_sticks(model):
    summary = simulate(model, Scenario(duration=4.0, window=(0.0, 4.0)), make_resolver("pinv")).summary
    assert summary["joint_velocity_error_rms"] == 0.0
    assert summary["stick_events"] == 0 and summary["stuck_time_s"] == [0.0] * 7


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"plant": "hydraulic"}, "plant"),
        ({"plant": "servo", "physics_step": 1e-6, "control_period": 0.1}, "physics_step"),
        ({"physics_step": 0.2}, "physics_step"),
        ({"servo": {"bandwidth": -1.0}}, "servo.bandwidth"),
        ({"servo": {"integral_time": 0.0}}, "servo.integral_time"),
        ({"servo": {"torque_limit": (1.0, 2.0)}}, "servo.torque_limit"),
        ({"servo": {"torque_limit": 0.0}}, "servo.torque_limit"),
        ({"servo": {"command_profile": "jump"}}, "servo.command_profile"),
        ({"servo": {"dq_now": "guess"}}, "servo.dq_now"),
        ({"servo": {"inertia_refresh": 0.0}}, "servo.inertia_refresh"),
        ({"servo": {"gain": 1.0}}, "servo"),
        ({"friction_scale": (1.0,) * 6}, "friction_scale"),
        ({"friction_scale": (-1.0,) * 7}, "friction_scale"),
        ({"plant": "servo", "friction_scale": (1.0,) * 6 + (0.0,)}, "friction_scale"),
    ],
)
def test_bad_servo_scenarios_name_the_field(changes, field):
    with pytest.raises(ScenarioError) as info:
        Scenario().with_changes(**changes)
    assert info.value.field == field


def test_compiled_lugre_matches_the_python_model():
    """JointServo's torque and bristle_limit are solvers.friction.LuGre's (eq. 6), per joint with its scale."""
    from solvers.friction import FrictionParameters, LuGre

    lugre = LuGre(FrictionParameters(), 3e-3)
    scale = np.array([1.0, 40.0])
    p = lugre.parameters
    joint = _native.JointServo(
        2, 30.0, 0.1, np.array([1e3, 1e3]), True, p.sigma0 * scale, p.sigma1 * scale, p.sigma2 * scale,
        p.coulomb * scale, p.stiction * scale, 3e-3, False, True,
    )
    rng = np.random.default_rng(3)
    for z, rate in zip(rng.uniform(-2e-5, 2e-5, 50), rng.uniform(-1e-2, 1e-2, 50)):
        for i in range(2):
            assert joint.torque(i, z, rate) == pytest.approx(scale[i] * lugre.torque(z, rate), rel=1e-12, abs=1e-12)
            assert joint.bristle_limit(i, rate) == pytest.approx(lugre.bristle_limit(rate), rel=1e-12)


#: continuous metrics (on a 10 s run a count such as low_speed_fraction moves in steps of ~5 %)
SENSITIVITY_METRICS = ("ee_position_error_rms", "ee_orientation_error_rms", "joint_velocity_error_rms", "motor_torque_total_variation")


def _short_servo(model, **changes):
    """pinv on a 10 s version of the paper's manoeuvre, servo plant."""
    scenario = Scenario().with_changes(plant="servo", duration=10.0, window=(1.0, 9.0), **changes)
    return simulate(model, scenario, make_resolver("pinv")).summary


@pytest.fixture(scope="module")
def short_default(model):
    return _short_servo(model)


def test_inertia_refresh_rate_barely_moves_the_metrics(model, short_default):
    """Holding M and c for the default 5 ms against refreshing them every 10 physics steps (0.25 ms),
    on a manoeuvre 4x faster than the paper's (on the paper's own the change is < 0.1 %, docs/servo.md)."""
    fine = _short_servo(model, servo={"inertia_refresh": 2.5e-4})
    for name in SENSITIVITY_METRICS:
        assert short_default[name] == pytest.approx(fine[name], rel=2e-2), name


def test_halving_the_physics_step_changes_the_metrics_by_under_one_percent(model, short_default):
    halved = _short_servo(model, physics_step=Scenario().physics_step / 2)
    for name in SENSITIVITY_METRICS:
        assert short_default[name] == pytest.approx(halved[name], rel=1e-2), name
