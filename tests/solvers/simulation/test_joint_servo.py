"""The compiled physics steps (solvers._native.JointServo) against their numpy twin
(solvers.simulation.plants.joint_servo.JointServo), driven with identical inputs.

Tolerance: every recorded quantity agrees to 1e-10 of its largest magnitude over the run. The two do
the same floating-point operations in a different order (Eigen's LLT and products against LAPACK's LU
and numpy's BLAS), so they differ by rounding only: at most 1.3e-12 measured over these runs. A
modelling difference is orders of magnitude above that (measured by planting it in the twin): the
friction's implicit slope 10 % off moves the run by 1e-3 to 2e-2 of its scale, the ramp taken one
physics step late by 1e-2, the bristles updated at the old rate by 4e-2 to 0.15, no anti-windup by ~1.6.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solvers import _native
from solvers.friction import FrictionParameters
from solvers.simulation import Scenario
from solvers.simulation.dynamics import orbital_dynamics
from solvers.simulation.plants import joint_servo

TOLERANCE = 1e-10
#: physics step, s, and steps per call (one M, c refresh per call, as the plant's default 5 ms / 25 us)
DT, STEPS = 1e-4, 50
STATE = ("dq", "z", "xi", "tau", "ddq", "friction")
#: per-joint torque limits, N m: joint 1 (~1e4 kg m^2 about its axis) saturates on the command jump,
#: the wrist (~1 kg m^2) never does.
TORQUE_LIMIT = np.array([40.0, 1e4, 1e4, 1e4, 1e4, 1e4, 200.0])
#: commanded rates as multiples of v_s, per segment of the run: below v_s (the wrist sticks), a jump
#: well above it (sliding; joint 1 saturates), back down (the integrator unwinds), then reversed.
SEGMENTS = ((0.3, 8), (40.0, 8), (10.0, 8), (-20.0, 8))
SCALE = np.array([1.0, 1.0, 2.0, 1.0, 0.5, 3.0, 1.0])  # per-joint friction factors, as friction_scale


@pytest.fixture(scope="module")
def dynamics(paper_model):
    return orbital_dynamics(paper_model)


def _constructor_args(friction: bool, friction_feedforward: bool, v_s: float):
    p = FrictionParameters()
    constants = [getattr(p, name) * SCALE for name in ("sigma0", "sigma1", "sigma2", "coulomb", "stiction")]
    return (7, 30.0, 4.0 / 30.0, TORQUE_LIMIT, friction, *constants, v_s, friction_feedforward, True)


def _run_both(paper_model, dynamics, *, friction: bool, friction_feedforward: bool, profile: str):
    """Drive the compiled class and the twin through :data:`SEGMENTS`; M and c are refreshed from
    the twin's state each call and handed to both. Returns per-call records of both and the twin."""
    v_s = Scenario().stribeck_velocity
    args = _constructor_args(friction, friction_feedforward, v_s)
    compiled, twin = _native.JointServo(*args), joint_servo.JointServo(*args)
    q_full = paper_model.configuration(Scenario().q0)
    v_full = np.zeros(paper_model.model.nv)
    previous = np.zeros(7)
    records = {"compiled": [], "twin": []}
    direction = np.array([0.1, -0.1, 0.1, 0.3, -1.0, 1.0, 1.0])
    for level, calls in SEGMENTS:
        command = level * v_s * direction
        for call in range(calls):
            if profile == "ramp" and call == 0:  # the first call of a segment ramps from the last command
                start, rate = previous, (command - previous) / (STEPS * DT)
            else:
                start, rate = command, np.zeros(7)
            mass = pin.crba(dynamics.model, dynamics.data, q_full).copy()
            bias = pin.nonLinearEffects(dynamics.model, dynamics.data, q_full, v_full).copy()
            for name, servo in (("compiled", compiled), ("twin", twin)):
                before_xi = servo.xi
                displacement, base_twist = servo.advance(mass, bias, start, rate, STEPS, DT)
                row = {name_: getattr(servo, name_) for name_ in STATE}
                row.update(displacement=displacement, base_twist=base_twist, xi_before=before_xi,
                           work=np.array([servo.motor_work, servo.friction_work]))
                records[name].append(row)
            q_full = pin.integrate(dynamics.model, q_full, displacement)
            v_full = np.concatenate([base_twist, twin.dq])
            previous = command
        # The paper mode redraws the bristles at control ticks: set the same state in both.
        redrawn = 0.5 * np.array([twin.bristle_limit(i, rate) for i, rate in enumerate(twin.dq)]) * direction
        compiled.z, twin.z = redrawn, redrawn
    return records, twin, v_s


CASES = [
    pytest.param(True, False, "hold", id="lugre-hold"),
    pytest.param(True, True, "hold", id="lugre-feedforward-hold"),
    pytest.param(True, False, "ramp", id="lugre-ramp"),
    pytest.param(True, True, "ramp", id="lugre-feedforward-ramp"),
    pytest.param(False, False, "hold", id="none-hold"),
    pytest.param(False, True, "ramp", id="none-feedforward-ramp"),  # the flag acts only with friction
]


@pytest.mark.parametrize("friction, friction_feedforward, profile", CASES)
def test_compiled_physics_steps_match_the_numpy_twin(paper_model, dynamics, friction, friction_feedforward, profile):
    """Both classes through sticking, sliding, saturation and reversal: the same state, torques,
    works, displacement and base twist after every call."""
    records, _, v_s = _run_both(paper_model, dynamics, friction=friction, friction_feedforward=friction_feedforward,
                                profile=profile)
    compiled, twin = records["compiled"], records["twin"]
    for name in compiled[0]:
        expected = np.array([row[name] for row in twin])
        got = np.array([row[name] for row in compiled])
        scale = np.abs(expected).max()
        assert np.abs(got - expected).max() <= TOLERANCE * scale, name

    # What the run covered, so a pass means these regimes agree (not that the run missed them).
    dq = np.array([row["dq"] for row in twin]) / v_s
    calls = SEGMENTS[0][1]
    wrist = dq[:, 6]  # ~1 kg m^2: its servo torque under the 0.3 v_s command is well below T_s
    if friction and not friction_feedforward:  # it sticks (presliding only), then slides
        assert np.abs(wrist[:calls]).max() < 1.0 and abs(wrist[calls - 1]) < 0.05
    elif friction:  # T_ss(0.3 v_s) ~ T_s breaks it away and, sliding friction being lower, overshoots
        assert wrist[calls - 1] > 1.0
    else:  # without friction it follows the command
        assert wrist[calls - 1] > 0.2
    assert np.abs(wrist[calls:]).max() > 10.0
    saturated = np.array([np.abs(row["tau"]) == TORQUE_LIMIT for row in twin])
    assert saturated[:, 0].any() and not saturated[:, 6].any()
    # Anti-windup: over a call that starts and ends with joint 1 saturated, its integral stops
    # (conditional integration) in some calls and integrates the error back in others.
    xi_change = np.array([row["xi"][0] - row["xi_before"][0] for row in twin])
    across = saturated[1:, 0] & saturated[:-1, 0]
    assert (xi_change[1:][across] == 0.0).any() and (xi_change[1:][across] != 0.0).any()


def test_friction_feedforward_changes_the_torque_only_with_friction(paper_model, dynamics):
    """The twin's options act as named: T_ss(theta_dot_cmd) adds to the torque under LuGre friction;
    with friction off the flag changes nothing (as in the compiled class)."""
    with_ff, _, _ = _run_both(paper_model, dynamics, friction=True, friction_feedforward=True, profile="hold")
    without, _, _ = _run_both(paper_model, dynamics, friction=True, friction_feedforward=False, profile="hold")
    assert not np.allclose(with_ff["twin"][0]["tau"], without["twin"][0]["tau"])
    none_ff, _, _ = _run_both(paper_model, dynamics, friction=False, friction_feedforward=True, profile="hold")
    none, _, _ = _run_both(paper_model, dynamics, friction=False, friction_feedforward=False, profile="hold")
    assert all(np.array_equal(a["tau"], b["tau"]) for a, b in zip(none_ff["twin"], none["twin"]))


def test_zero_steps_leave_the_state_as_it_was(paper_model, dynamics):
    """advance(steps=0) moves nothing and keeps tau, ddq and the works of the last step, in both."""
    args = _constructor_args(True, False, Scenario().stribeck_velocity)
    q_full = paper_model.configuration(Scenario().q0)
    mass = pin.crba(dynamics.model, dynamics.data, q_full).copy()
    bias = np.zeros(mass.shape[0])
    for servo in (_native.JointServo(*args), joint_servo.JointServo(*args)):
        servo.advance(mass, bias, np.full(7, 1e-2), np.zeros(7), 10, DT)
        before = {name: getattr(servo, name) for name in STATE}
        displacement, _ = servo.advance(mass, bias, np.full(7, 1e-2), np.zeros(7), 0, DT)
        assert not displacement.any()
        for name in STATE:
            assert np.array_equal(getattr(servo, name), before[name]), name


def test_the_twin_checks_sizes_as_the_compiled_class_does(paper_model):
    args = _constructor_args(True, False, 3e-3)
    for cls in (_native.JointServo, joint_servo.JointServo):
        servo = cls(*args)
        with pytest.raises(ValueError):
            servo.dq = np.zeros(6)
        with pytest.raises(ValueError):
            servo.advance(np.eye(13), np.zeros(12), np.zeros(7), np.zeros(7), 1, DT)
        with pytest.raises(ValueError):
            cls(*args[:2], 0.0, *args[3:])  # integral_time
