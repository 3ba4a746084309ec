"""The servo plant's options against contract and physics facts, on short runs.

``dq_now`` (what the resolver is given as theta_dot_now), ``friction_feedforward`` (the Stribeck
curve T_ss(theta_dot_cmd) added to the torque), ``command_profile`` (the set point held or ramped
over the control period), and cancellation of a servo run as of a kinematic one.

Most runs use a slow manoeuvre: the paper's path scaled to 3 % of its displacement and a tenth of
its duration (4 s), so the joints move at ~0.3x the paper's rates and ~3x its accelerations,
without torque saturation under pinv, and the wrist (joint 7, ~1 kg m^2) crosses the Stribeck band.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solvers import _native
from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, SimulationCancelled, simulate
from solvers.simulation.trajectory import goal_rotation

DURATION = 4.0
WRIST = 6


def slow_scenario(model, **changes) -> Scenario:
    """:data:`DURATION` s along 3 % of the paper's path (position and rotation), servo plant."""
    paper = Scenario()
    start = model.kinematics(model.configuration(paper.q0))
    position = start.ee_position + 0.03 * (np.asarray(paper.target_pose[:3]) - start.ee_position)
    turn = pin.log3(goal_rotation(paper.target_pose[3:], "rpy") @ start.ee_rotation.T)
    rotation = pin.exp3(0.03 * turn) @ start.ee_rotation
    return paper.with_changes(plant="servo", duration=DURATION, target_pose=(*position, *pin.log3(rotation)),
                              orientation_convention="rotvec", **changes)


class RecordingResolver:
    """gpm, recording the theta_dot_now of every task it is given."""

    def __init__(self):
        self.inner = make_resolver("gpm")
        self.name, self.parameters = self.inner.name, self.inner.parameters
        self.dq_now = []

    def resolve(self, task):
        self.dq_now.append(np.array(task.dq_now, dtype=float))
        return self.inner.resolve(task)


@pytest.mark.parametrize("source", ["measured", "command"])
def test_dq_now_is_the_measured_rate_or_the_previous_command(paper_model, source):
    """The resolver sees, at sample k, the plant's measured theta_dot_k or the command it sent at
    k - 1 (zero at k = 0), bit for bit; on the servo plant the two differ."""
    scenario = slow_scenario(paper_model, window=(0.0, DURATION), servo={"dq_now": source})
    resolver = RecordingResolver()
    series = simulate(paper_model, scenario, resolver).series
    seen = np.array(resolver.dq_now)
    assert seen.shape == series["dq"].shape  # the window spans the run: every sample reached gpm
    previous_command = np.vstack([np.zeros((1, paper_model.dof)), series["dq_cmd"][:-1]])
    expected, other = (series["dq"], previous_command) if source == "measured" else (previous_command, series["dq"])
    assert np.array_equal(seen, expected)
    assert np.abs(seen - other).max() > scenario.stribeck_velocity  # the servo lags: the choice matters


def _per_joint_velocity_error(result):
    series, (t1, t2) = result.series, result.scenario.window
    window = (series["t"] >= t1 - 1e-9) & (series["t"] <= t2 + 1e-9)
    return np.sqrt(np.mean((series["dq"] - series["dq_cmd"])[window] ** 2, axis=0))


def test_friction_feedforward_breaks_the_wrist_away_and_overshoots(paper_model):
    """Under LuGre, T_ss(theta_dot_cmd) for a command below v_s is ~T_s (1.5 N m), the breakaway
    torque: the wrist no longer sticks under slow commands (stuck time 1.5 s -> 0.6 s measured),
    but once it slides the friction drops to T_c (1 N m) and the surplus drives it to several v_s
    past its command, so its velocity error doubles (5.5e-3 -> 1.2e-2 rad/s rms measured) and with
    it the run's joint_velocity_error_rms; the other joints' errors move by < 1 % of that. (On the
    paper's 40 s run pinv's and qp's joint_velocity_error_rms also rise with it, docs/servo.md.)"""
    resolver = make_resolver("pinv")
    off = simulate(paper_model, slow_scenario(paper_model), resolver)
    on = simulate(paper_model, slow_scenario(paper_model, servo={"friction_feedforward": True}), resolver)
    assert on.summary["stuck_time_s"][WRIST] < off.summary["stuck_time_s"][WRIST]
    error_off, error_on = _per_joint_velocity_error(off), _per_joint_velocity_error(on)
    assert error_on[WRIST] > 1.5 * error_off[WRIST]
    assert np.abs(error_on[:WRIST] - error_off[:WRIST]).max() < 0.01 * (error_on[WRIST] - error_off[WRIST])
    assert on.summary["joint_velocity_error_rms"] > off.summary["joint_velocity_error_rms"]
    v_s = off.scenario.stribeck_velocity
    slow = np.abs(on.series["dq_cmd"][:, WRIST]) < v_s
    assert (np.abs(on.series["dq"][slow, WRIST]) > 3 * v_s).any()  # overshoot under a sub-v_s command


class _SteppedJointServo(_native.JointServo):
    """The compiled joints, advanced one physics step per call so every step's set point and
    motor torque are recorded (same arithmetic: J_bm is frozen over a call either way)."""

    log: list = []

    def advance(self, mass, bias, cmd0, cmd_rate, steps, dt):
        total = None
        for step in range(steps):
            setpoint = cmd0 + (step * dt) * cmd_rate
            displacement, base_twist = super().advance(mass, bias, setpoint, cmd_rate, 1, dt)
            total = displacement if total is None else total + displacement
            self.log.append((setpoint, self.tau))
        return total, base_twist


def _stepped_run(model, monkeypatch, resolver, profile):
    monkeypatch.setattr(_native, "JointServo", _SteppedJointServo)
    _SteppedJointServo.log = []
    # 100 us physics steps: a quarter of the per-step Python calls; the hold/ramp contrast is the servo's, not the step's
    scenario = slow_scenario(model, physics_step=1e-4, servo={"command_profile": profile})
    result = simulate(model, scenario, make_resolver(resolver))
    setpoint, tau = (np.array(column) for column in zip(*_SteppedJointServo.log))
    return result, setpoint, tau


@pytest.mark.parametrize("resolver, ratio", [("pinv", 10.0), ("gpm", 1.2)])
def test_ramp_makes_the_set_point_continuous_and_the_torque_smoother(paper_model, monkeypatch, resolver, ratio):
    """hold: the set point jumps by the whole command change at each tick, and the PI's torque with
    it (H* K delta theta_dot_cmd, then decaying); ramp: the set point moves by at most 1/steps of a
    tick's change per physics step, the torque jumps only by H* delta theta_ddot_cmd at ticks, and
    its total variation over the physics steps is lower: 35x for pinv's smooth commands, 1.5x for
    gpm's jumpy ones (measured; qp 16x). The metric motor_torque_total_variation, sampled at the
    control rate, shows the opposite (pinv 85 N m hold, 880 ramp): at the end of a period hold's
    torque spike has decayed while ramp's feed-forward H* theta_ddot_cmd is still on."""
    hold, hold_setpoint, hold_tau = _stepped_run(paper_model, monkeypatch, resolver, "hold")
    ramp, ramp_setpoint, ramp_tau = _stepped_run(paper_model, monkeypatch, resolver, "ramp")
    steps = len(hold_setpoint) // hold.scenario.steps
    assert np.abs(np.diff(hold_setpoint, axis=0)).max() == np.abs(np.diff(hold.series["dq_cmd"][:-1], axis=0)).max()
    # ramp's first period starts from rest; the last sample's command is never applied
    ramp_commands = np.vstack([np.zeros((1, paper_model.dof)), ramp.series["dq_cmd"][:-1]])
    tick_change = np.abs(np.diff(ramp_commands, axis=0)).max()
    assert np.abs(np.diff(ramp_setpoint, axis=0)).max() <= tick_change / steps * (1 + 1e-9)
    assert np.abs(np.diff(ramp_tau, axis=0)).sum() * ratio < np.abs(np.diff(hold_tau, axis=0)).sum()


def test_a_servo_run_cancels_at_the_step_should_stop_turns_true(paper_model):
    """As for the kinematic plant (tests/solvers/simulation/test_runner.py): checked before every
    control step, so a servo run stops at the step where should_stop first answers true."""
    calls = []

    def should_stop():
        calls.append(None)
        return len(calls) > 5

    scenario = slow_scenario(paper_model)
    with pytest.raises(SimulationCancelled) as info:
        simulate(paper_model, scenario, make_resolver("pinv"), should_stop=should_stop)
    assert info.value.step == 5 and info.value.steps == scenario.steps
    fractions = []
    simulate(paper_model, scenario, make_resolver("pinv"), progress=fractions.append)
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and 10 <= len(fractions) <= 110
