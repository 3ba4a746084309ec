"""The servo plant's physics steps in numpy: the reference twin of ``solvers._native.JointServo``.

:class:`JointServo` has the compiled class's name, constructor, methods and state, and steps the
same maths, written for reading rather than speed; the servo plant
(:mod:`.servo`) runs the compiled one, and tests/solvers/simulation/test_joint_servo.py drives both
with the same inputs and checks they agree.

**Base elimination.** ``advance`` receives the floating-base mass matrix ``M`` (b+n square, base
first) and bias ``c`` (b+n) of eq. 7, ``M(q) [a_b; theta_ddot] + c(q, v) = [0; tau - T_f]``, and
freezes them over its steps. With zero momentum and an unactuated base the base rows give
``v_b = J_bm theta_dot`` and the joint rows

    H* theta_ddot + c* = tau - T_f                                                      (eq. 7)
    X = M_bb^{-1} M_bm,   H* = M_mm - M_mb X,   c* = c_m - X^T c_b,   J_bm = -X.

**Servo** (decoupled velocity PI on H*, conditional-integration anti-windup, saturated): with the
command ``theta_dot_cmd(s) = cmd0 + s cmd_rate`` at ``s`` seconds into the call,

    e = theta_dot_cmd - theta_dot,
    u = H* (K (e + xi / T_i) + theta_ddot_cmd) + c*  [+ T_ss(theta_dot_cmd)],
    tau = clamp(u, -tau_max, tau_max),
    xi <- xi + dt e  unless joint i is saturated and e_i u_i > 0 (the error drives it further),

where ``H* theta_ddot_cmd + c*`` (``theta_ddot_cmd = cmd_rate``) is the model feed-forward and the
Stribeck curve ``T_ss`` the optional friction feed-forward (eq. 6 at dz/dt = 0).

**LuGre friction** (eq. 6, :class:`solvers.friction.LuGre`, one per joint with its own constants):
``T_f = sigma0 z + sigma1 dz/dt + sigma2 theta_dot``, ``dz/dt = theta_dot - |theta_dot| z / g``.

**Step** of length dt: semi-implicit Euler with the friction's dependence on the new rate taken
linearly implicit, with the slope ``D = diag(sigma1 + sigma2 + sigma0 dt)`` it has while sticking,

    (H* + dt D) theta_dot+ = H* theta_dot + dt (tau - c* - T_f(z, theta_dot) + D theta_dot),
    theta_ddot = (theta_dot+ - theta_dot) / dt,     delta_theta += dt theta_dot+,
    z+ = z_ss + (z - z_ss) exp(-|theta_dot+| dt / g(theta_dot+))   (:meth:`LuGre.step`, rate held).

The work the motors and the friction do is accumulated as ``dt tau . theta_dot+`` and
``dt (T_f + D (theta_dot+ - theta_dot)) . theta_dot+`` (the friction torque the implicit step used).
Without friction (``friction=False``) T_f and D are zero and z stays as set.

One difference from the compiled class: the LuGre constants must lie in
:data:`solvers.friction.PARAMETER_RANGES` (with T_s >= T_c), as every scenario's do, since each
joint's model is a checked :class:`~solvers.friction.LuGre`.
"""

from __future__ import annotations

import numpy as np

from ...friction import FrictionParameters, LuGre


class JointServo:
    """Servoed joints with LuGre friction on the base-eliminated arm dynamics (numpy reference).

    Args mirror ``solvers._native.JointServo``: ``joints`` n; ``bandwidth`` K (rad/s);
    ``integral_time`` T_i (s, may be infinite); ``torque_limit`` tau_max (n,) N m; ``friction``
    (LuGre on or off); ``sigma0`` .. ``stiction`` (n,) each joint's eq. 6 constants;
    ``stribeck_velocity`` v_s (rad/s); ``friction_feedforward`` (add T_ss(theta_dot_cmd));
    ``model_feedforward`` (add H* theta_ddot_cmd + c*).

    State: ``dq``, ``z``, ``xi`` (settable, one entry per joint), ``tau``, ``friction`` (T_f at the
    state after the last ``advance``), ``ddq`` (of the last step), ``motor_work``,
    ``friction_work`` (J, accumulated).
    """

    def __init__(self, joints, bandwidth, integral_time, torque_limit, friction, sigma0, sigma1, sigma2, coulomb,
                 stiction, stribeck_velocity, friction_feedforward, model_feedforward):
        if joints < 1:
            raise ValueError("joints must be >= 1")
        per_joint = [np.array(v, dtype=float) for v in (torque_limit, sigma0, sigma1, sigma2, coulomb, stiction)]
        if any(v.shape != (joints,) for v in per_joint):
            raise ValueError("per-joint parameters must have one entry per joint")
        if not integral_time > 0.0:
            raise ValueError("integral_time must be > 0")
        if not stribeck_velocity > 0.0:
            raise ValueError("stribeck_velocity must be > 0")
        self.n = int(joints)
        self.gain, self.integral_time = float(bandwidth), float(integral_time)
        self.limit = per_joint[0]
        self.has_friction = bool(friction)
        self.friction_feedforward, self.model_feedforward = bool(friction_feedforward), bool(model_feedforward)
        self.lugre = [
            LuGre(FrictionParameters(sigma0=s0, sigma1=s1, sigma2=s2, coulomb=tc, stiction=ts), stribeck_velocity)
            for s0, s1, s2, tc, ts in zip(*(v.tolist() for v in per_joint[1:]))
        ]
        self._dq, self._z, self._xi = np.zeros(joints), np.zeros(joints), np.zeros(joints)
        self._tau, self._friction, self._ddq = np.zeros(joints), np.zeros(joints), np.zeros(joints)
        self.motor_work = self.friction_work = 0.0

    # -- state, size-checked as the compiled setters are ------------------------------------------
    def _checked(self, value, name):
        value = np.array(value, dtype=float)
        if value.shape != (self.n,):
            raise ValueError(f"{name} must have one entry per joint")
        return value

    dq = property(lambda self: self._dq.copy(), lambda self, v: setattr(self, "_dq", self._checked(v, "dq")))
    z = property(lambda self: self._z.copy(), lambda self, v: setattr(self, "_z", self._checked(v, "z")))
    xi = property(lambda self: self._xi.copy(), lambda self, v: setattr(self, "_xi", self._checked(v, "xi")))
    tau = property(lambda self: self._tau.copy())
    friction = property(lambda self: self._friction.copy())
    ddq = property(lambda self: self._ddq.copy())

    # -- eq. 6 per joint ---------------------------------------------------------------------------
    def bristle_limit(self, joint: int, rate: float) -> float:
        """g(theta_dot) of joint ``joint`` (rad), eq. 6."""
        return float(self.lugre[joint].bristle_limit(rate))

    def torque(self, joint: int, z: float, rate: float) -> float:
        """T_f of joint ``joint`` (N m) at bristle state ``z`` and rate ``rate``, eq. 6."""
        return float(self.lugre[joint].torque(z, rate))

    def _friction_torques(self, z, dq):
        return np.array([lugre.torque(zi, rate) for lugre, zi, rate in zip(self.lugre, z, dq)])

    def _steady_friction(self, dq):
        return np.array([lugre.steady_state(rate) for lugre, rate in zip(self.lugre, dq)])

    def _bristle_step(self, z, dq, dt):
        return np.array([lugre.step(zi, rate, dt) for lugre, zi, rate in zip(self.lugre, z, dq)])

    # -- the physics steps ------------------------------------------------------------------------
    def advance(self, mass, bias, cmd0, cmd_rate, steps, dt):
        """``steps`` physics steps of length ``dt`` with M and c frozen (module docstring).

        Returns the generalized displacement ``[J_bm delta_theta; delta_theta]`` (b+n) to integrate
        the configuration with, and the base twist ``J_bm theta_dot`` at the end (b).
        """
        mass, bias, cmd0, cmd_rate = self._checked_inputs(mass, bias, cmd0, cmd_rate, steps, dt)
        inertia, coriolis, base_jacobian = _eliminate_base(mass, bias, self.n)
        slope = self._implicit_slope(dt)
        implicit = inertia + dt * np.diag(slope)
        dq, z, xi = self._dq.copy(), self._z.copy(), self._xi.copy()
        displacement = np.zeros(self.n)
        for step in range(steps):
            command = cmd0 + (step * dt) * cmd_rate
            error = command - dq
            friction = self._friction_torques(z, dq) if self.has_friction else np.zeros(self.n)
            tau, integrating = self._servo_torque(command, cmd_rate, error, xi, inertia, coriolis)
            xi = xi + np.where(integrating, dt * error, 0.0)
            rate = np.linalg.solve(implicit, inertia @ dq + dt * (tau - coriolis - friction + slope * dq))
            self._ddq = (rate - dq) / dt
            self._tau = tau
            self.motor_work += dt * float(tau @ rate)
            self.friction_work += dt * float((friction + slope * (rate - dq)) @ rate)
            dq = rate
            displacement = displacement + dt * dq
            if self.has_friction:
                z = self._bristle_step(z, dq, dt)
        self._dq, self._z, self._xi = dq, z, xi
        self._friction = self._friction_torques(z, dq) if self.has_friction else np.zeros(self.n)
        return np.concatenate([base_jacobian @ displacement, displacement]), base_jacobian @ dq

    def _checked_inputs(self, mass, bias, cmd0, cmd_rate, steps, dt):
        """M (b+n, b+n), c (b+n,) and the command's start and rate (n,) as float arrays; a
        ``ValueError`` as the compiled class raises for a wrong shape, steps < 0 or dt <= 0."""
        mass, bias = np.asarray(mass, dtype=float), np.asarray(bias, dtype=float)
        n = self.n
        size = mass.shape[0]
        b = size - n
        if mass.ndim != 2 or mass.shape[1] != size or b < 0 or bias.shape != (size,):
            raise ValueError(f"mass must be (b+n, b+n) and bias (b+n,) with n = {n}")
        cmd0, cmd_rate = np.asarray(cmd0, dtype=float), np.asarray(cmd_rate, dtype=float)
        if cmd0.shape != (n,) or cmd_rate.shape != (n,):
            raise ValueError("commands must have n entries")
        if steps < 0 or not dt > 0.0:
            raise ValueError("steps must be >= 0 and dt > 0")
        return mass, bias, cmd0, cmd_rate

    def _implicit_slope(self, dt):
        """D's diagonal, sigma1 + sigma2 + sigma0 dt per joint (zeros without friction)."""
        if not self.has_friction:
            return np.zeros(self.n)
        constants = [lugre.parameters for lugre in self.lugre]
        return np.array([p.sigma1 + p.sigma2 + dt * p.sigma0 for p in constants])

    def _servo_torque(self, command, cmd_rate, error, xi, inertia, coriolis):
        """(tau, the joints whose integrator runs): the PI demand on H* with the feed-forwards,
        saturated at tau_max, and conditional integration (anti-windup)."""
        demand = self.gain * (error + xi / self.integral_time)
        if self.model_feedforward:
            demand = demand + cmd_rate
        u = inertia @ demand
        if self.model_feedforward:
            u = u + coriolis
        if self.friction_feedforward and self.has_friction:
            u = u + self._steady_friction(command)
        saturated = np.abs(u) > self.limit
        tau = np.where(saturated, np.copysign(self.limit, u), u)
        return tau, ~(saturated & (error * u > 0.0))


def _eliminate_base(mass, bias, n):
    """(H*, c*, J_bm) of eq. 7 with zero momentum: X = M_bb^{-1} M_bm, H* = M_mm - M_mb X
    (symmetrised), c* = c_m - X^T c_b, J_bm = -X."""
    b = mass.shape[0] - n
    coupling = np.linalg.solve(mass[:b, :b], mass[:b, b:]) if b else np.zeros((0, n))  # X
    inertia = mass[b:, b:] - mass[b:, :b] @ coupling  # H*
    inertia = 0.5 * (inertia + inertia.T)
    coriolis = bias[b:] - coupling.T @ bias[:b]  # c*
    return inertia, coriolis, -coupling
