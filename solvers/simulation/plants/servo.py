"""The servo plant: free-floating rigid-body dynamics with LuGre friction and servoed joints.

**Dynamics.** In orbit (zero gravity, no external wrench) the floating-base equations of motion are
``M(q) [a_b; theta_ddot] + c(q, v) = [0; tau - T_f]`` (eq. 7) with the base unactuated. The system
starts at rest, so its linear and angular momentum are zero and stay zero; the base rows then give
``v_b = J_bm theta_dot`` (eq. 3) and eliminate the base from the joint equations exactly:

    H* theta_ddot + c* = tau - T_f,   H* = M_mm - M_mb M_bb^{-1} M_bm,   c* = c_m - M_mb M_bb^{-1} c_b,

with ``M`` from Pinocchio's ``crba`` and ``c`` from ``nonLinearEffects`` (zero gravity). These are
refreshed from the plant's state every ``servo.inertia_refresh`` seconds (default 5 ms) and held
over the physics steps in between (the arm moves < 1e-3 rad in that time; refreshing every 1 ms
instead changes the metrics by < 0.2 %, docs/servo.md).

**Integration** at ``physics_step`` (default 25 us; each control period is split evenly):
semi-implicit Euler, ``theta_dot+ = theta_dot + dt theta_ddot``, ``theta+ = theta + dt theta_dot+``,
with the friction torque's dependence on the new rate taken implicitly (linearised with the slope
``sigma1 + sigma2 + sigma0 dt`` it has while the joint sticks, so the stiff bristles, sigma0 = 1e5
N m/rad on a 0.75 kg m^2 wrist, cannot make the step unstable), and the LuGre bristle state advanced
with its exact update for the new rate held over the step (:class:`solvers.friction.LuGre`). The base
pose moves by ``J_bm delta_theta`` (Lie-group exponential) over each refresh interval. The
scheme is first order: the default step is where halving it changes pinv's and gpm's metrics by
< 1 % (docs/servo.md has the study; the wrist's presliding dynamics, sigma0 on 0.75 kg m^2 with a
~2 ms time constant, are what needs the small step).

**Servo.** Each joint tracks the resolver's command theta_dot_cmd, held over the control period
(``command_profile = "hold"``) or ramped from the previous command (``"ramp"``), with a decoupled
velocity PI loop on the base-eliminated inertia plus model feed-forward:

    u = H* (K (e + xi / T_i) + theta_ddot_cmd) + c*  [+ T_ss(theta_dot_cmd)],   e = theta_dot_cmd - theta_dot,
    tau = clamp(u, -tau_max, tau_max),   xi' = e  unless the joint is saturated and e drives it further.

With H* in the loop each joint sees ``e'' + K e' + (K / T_i) e = 0`` whatever the arm's pose (fixed
per-joint gains diverge when joints 1 and 3 line up and the q1 - q3 mode's inertia drops ~600x).
Defaults: K = 30 rad/s (a harmonic-drive velocity loop's typical 20-50 rad/s) and T_i = 4 / K, the
critically damped choice (double pole at -K/2). The torque limit defaults to 200 N m, six times
the peak torque of pinv's motion on the kinematic plant (33 N m): smooth commands never saturate,
velocity jumps do (gpm's need up to 2.2 kN m on the kinematic plant). The physics steps run compiled
(``solvers._native.JointServo``, solvers/native/servo.cpp); Pinocchio is called once per refresh. Their
numpy reference twin, same name and interface, is :class:`.joint_servo.JointServo` (the maths step by
step; tests/solvers/simulation/test_joint_servo.py checks the two agree).

**Paper friction mode.** At every control sample where the measured |theta_dot_i| < v_s the bristle
state is redrawn as in :func:`solvers.friction.friction_series` (same seeded stream).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from ... import _native
from ...friction import FieldValueError, LuGre
from ...model import FreeFloatingModel
from ..dynamics import orbital_dynamics

COMMAND_PROFILES = ("hold", "ramp")
DQ_NOW_SOURCES = ("measured", "command")
#: Accepted servo bandwidth K, rad/s (above ~1e4 the loop is stiffer than any sensible physics step).
BANDWIDTH_RANGE = (0.0, 1e4)
#: Accepted torque limits, N m.
TORQUE_LIMIT_RANGE = (1e-6, 1e9)


class ServoParameterError(FieldValueError):
    """A servo parameter is out of range; ``field`` names it."""


@dataclass(frozen=True)
class ServoParameters:
    """The joint servo of the servo plant (see the module docstring for the loop).

    Attributes:
        bandwidth: K, rad/s (0 turns the feedback off).
        integral_time: T_i, s; ``None`` means 4 / K (critically damped).
        torque_limit: motor torque limit tau_max, N m: one value for every joint or one per joint.
        command_profile: ``hold`` (theta_dot_cmd held over the control period) or ``ramp`` (linear
            from the previous command, reached at the next tick).
        dq_now: what the resolver gets as theta_dot_now: the ``measured`` joint rate or the previous
            ``command``.
        model_feedforward: add H* theta_ddot_cmd + c* (the torque the commanded motion needs).
        friction_feedforward: add the Stribeck curve T_ss(theta_dot_cmd) (eq. 6 at steady state).
        inertia_refresh: period of the M, c refresh from the plant's state, s.
    """

    bandwidth: float = 30.0
    integral_time: float | None = None
    torque_limit: float | tuple[float, ...] = 200.0
    command_profile: Literal["hold", "ramp"] = "hold"
    dq_now: Literal["measured", "command"] = "measured"
    model_feedforward: bool = True
    friction_feedforward: bool = False
    inertia_refresh: float = 5e-3

    @property
    def resolved_integral_time(self) -> float:
        """T_i, s: the given value, else 4 / K (infinite when K = 0)."""
        if self.integral_time is not None:
            return float(self.integral_time)
        return 4.0 / self.bandwidth if self.bandwidth > 0 else math.inf

    def torque_limits(self, joints: int) -> np.ndarray:
        """tau_max per joint, N m."""
        limit = np.asarray(self.torque_limit, dtype=float)
        return np.full(joints, float(limit)) if limit.ndim == 0 else limit.copy()

    def check(self, joints: int | None = None) -> None:
        """Raise :class:`ServoParameterError` naming the first parameter out of range."""
        low, high = BANDWIDTH_RANGE
        if not _finite(self.bandwidth) or not low <= self.bandwidth <= high:
            raise ServoParameterError("bandwidth", f"must be a finite number in [{low:g}, {high:g}] rad/s, got {self.bandwidth!r}")
        if self.integral_time is not None and (not _finite(self.integral_time) or self.integral_time <= 0):
            raise ServoParameterError("integral_time", f"must be a finite number > 0 s (or null), got {self.integral_time!r}")
        limits = self.torque_limit if isinstance(self.torque_limit, (tuple, list)) else (self.torque_limit,)
        low, high = TORQUE_LIMIT_RANGE
        if not limits or not all(_finite(v) and low <= v <= high for v in limits):
            raise ServoParameterError("torque_limit", f"must be numbers in [{low:g}, {high:g}] N m, got {self.torque_limit!r}")
        if isinstance(self.torque_limit, (tuple, list)) and joints is not None and len(self.torque_limit) != joints:
            raise ServoParameterError("torque_limit", f"must be one number or {joints} (one per joint), got {len(self.torque_limit)}")
        if self.command_profile not in COMMAND_PROFILES:
            raise ServoParameterError("command_profile", f"must be one of {', '.join(COMMAND_PROFILES)}, got {self.command_profile!r}")
        if self.dq_now not in DQ_NOW_SOURCES:
            raise ServoParameterError("dq_now", f"must be one of {', '.join(DQ_NOW_SOURCES)}, got {self.dq_now!r}")
        for name in ("model_feedforward", "friction_feedforward"):
            if not isinstance(getattr(self, name), bool):
                raise ServoParameterError(name, f"must be true or false, got {getattr(self, name)!r}")
        if not _finite(self.inertia_refresh) or not 1e-6 <= self.inertia_refresh <= 10.0:
            raise ServoParameterError("inertia_refresh", f"must be in [1e-06, 10] s, got {self.inertia_refresh!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool) and math.isfinite(value)


def physics_steps_per_period(control_period: float, physics_step: float) -> int:
    """Physics steps per control period: the period split evenly into steps <= ``physics_step``."""
    return max(1, math.ceil(control_period / physics_step - 1e-9))


class ServoPlant:
    """Rigid-body dynamics, LuGre friction and the joint servo, advanced in physics steps."""

    name = "servo"

    def __init__(self, model: FreeFloatingModel, scenario):
        self.model = model
        self.scenario = scenario
        servo = scenario.servo
        n = model.dof
        self.dynamics = orbital_dynamics(model)
        parameters = scenario.friction
        self.lugre = LuGre(parameters, scenario.friction_stribeck_velocity)
        self.friction_scale = scenario.joint_friction_scale(n)
        scaled = {name: getattr(parameters, name) * self.friction_scale for name in ("sigma0", "sigma1", "sigma2", "coulomb", "stiction")}
        self.joints = _native.JointServo(
            n, servo.bandwidth, servo.resolved_integral_time, servo.torque_limits(n), parameters.mode != "none",
            scaled["sigma0"], scaled["sigma1"], scaled["sigma2"], scaled["coulomb"], scaled["stiction"],
            self.lugre.stribeck_velocity, servo.friction_feedforward, servo.model_feedforward,
        )
        h = scenario.control_period
        self.substeps = physics_steps_per_period(h, scenario.physics_step)
        self.dt = h / self.substeps
        self.refresh = max(1, int(round(servo.inertia_refresh / self.dt)))
        self.ramp = servo.command_profile == "ramp"
        samples = scenario.steps + 1
        self.draws = None
        if parameters.mode == "paper":  # the stream friction_series draws: one per (sample, joint)
            self.draws = np.random.default_rng(scenario.seed).uniform(-1.0, 1.0, size=(samples, n))
        self.records = {name: np.zeros((samples, n)) for name in ("tau", "friction", "bristle", "ddq")}
        self.q_full = np.empty(model.model.nq)
        self.v_full = np.zeros(model.model.nv)
        self.previous_command = np.zeros(n)

    @property
    def dq(self) -> np.ndarray:
        """Measured joint rates, rad/s."""
        return self.joints.dq

    def start(self, q_full: np.ndarray) -> None:
        n = self.model.dof
        self.q_full = np.array(q_full, dtype=float)
        self.v_full = np.zeros(self.model.model.nv)
        self.joints.dq = np.zeros(n)
        self.joints.z = np.zeros(n)
        self.joints.xi = np.zeros(n)
        self.previous_command = np.zeros(n)

    def sample(self, k: int, dq_cmd: np.ndarray, base_jacobian: np.ndarray) -> np.ndarray:
        dq = self.joints.dq
        z = self.joints.z
        if self.draws is not None:
            crawling = np.abs(dq) < self.lugre.stribeck_velocity
            if crawling.any():
                redrawn = self.scenario.friction.bristle_range * self.lugre.bristle_limit(dq) * self.draws[k]
                z = np.where(crawling, redrawn, z)
                self.joints.z = z
        records = self.records
        records["tau"][k] = self.joints.tau
        records["ddq"][k] = self.joints.ddq
        records["bristle"][k] = z
        if self.draws is not None:  # the redrawn bristles change the torque
            records["friction"][k] = self.friction_scale * self.lugre.torque(z, dq)
        else:
            records["friction"][k] = self.joints.friction
        velocity = np.empty(self.model.model.nv)
        velocity[:6] = base_jacobian @ dq
        velocity[6:] = dq
        return velocity

    def advance(self, k: int, dq_cmd: np.ndarray, period: float) -> None:
        if self.ramp:
            start, rate = self.previous_command, (dq_cmd - self.previous_command) / period
        else:
            start, rate = dq_cmd, np.zeros_like(dq_cmd)
        pin_model, data = self.dynamics.model, self.dynamics.data
        crba, nle, integrate = pin.crba, pin.nonLinearEffects, pin.integrate
        q_full, v_full, done = self.q_full, self.v_full, 0
        while done < self.substeps:
            steps = min(self.refresh, self.substeps - done)
            mass = crba(pin_model, data, q_full)
            bias = nle(pin_model, data, q_full, v_full)
            displacement, base_twist = self.joints.advance(mass, bias, start + (done * self.dt) * rate, rate, steps, self.dt)
            q_full = integrate(pin_model, q_full, displacement)
            v_full = np.concatenate([base_twist, self.joints.dq])
            done += steps
        self.q_full, self.v_full = q_full, v_full
        self.previous_command = np.array(dq_cmd, dtype=float)

    def series(self, q_series: np.ndarray, v_series: np.ndarray, dq_cmd: np.ndarray) -> dict[str, np.ndarray]:
        records = self.records
        _, base_acceleration = self.dynamics.joint_torques(q_series, v_series, records["ddq"], records["friction"])
        return {**records, "base_acceleration": base_acceleration}
