"""Joint friction: the LuGre model of eq. 6, and the paper's random-bristle crawling mode.

Per joint, with bristle deflection ``z`` (rad) and joint rate ``theta_dot`` (rad/s):

    dz/dt = theta_dot - |theta_dot| z / g(theta_dot)                                   (eq. 6)
    T_f   = sigma0 z + sigma1 dz/dt + sigma2 theta_dot                                (eq. 6)
    g(theta_dot) = (T_c + (T_s - T_c) exp(-(theta_dot / theta_dot_e)^2)) / sigma0      (eq. 6)

with the Stribeck velocity ``theta_dot_e = v_s`` (the paper's 0.2 deg/s). At steady state
(dz/dt = 0) ``z_ss = sgn(theta_dot) g(theta_dot)`` and the friction is the Stribeck curve

    T_ss(theta_dot) = sgn(theta_dot) (T_c + (T_s - T_c) exp(-(theta_dot / v_s)^2)) + sigma2 theta_dot.

**Integration.** With sigma0 = 1e5 the ODE is stiff (time constant g / |theta_dot| ~ 1e-5 rad over
the joint rate). Holding ``theta_dot`` over a sub-step of length ``h`` makes it linear in ``z``, with
the exact solution

    z(t + h) = z_ss + (z(t) - z_ss) exp(-|theta_dot| h / g(theta_dot)),

which is unconditionally stable and needs no stiff solver (tested against scipy's Radau).

**Paper mode.** The paper says, citing Canudas de Wit et al., that below the Stribeck velocity
"z would be a rand vector within a certain range" and that this causes the crawling. Mode
``paper`` does exactly that on top of the LuGre update: at every control sample where
``|theta_dot_i| < v_s`` the bristle state is redrawn uniformly in ``[-r g, r g]`` (r =
``bristle_range``, g = g(theta_dot_i)), and dz/dt is eq. 6 evaluated at the drawn state. Draws come
from a seeded ``numpy.random.Generator`` (PCG64), so a run is reproducible bit for bit.

**Defaults.** The paper gives no sigma0, sigma1, sigma2, T_c, T_s; the defaults are Canudas de Wit
et al. (1995) Table I read in rotational units: sigma0 = 1e5 N m/rad, sigma1 = sqrt(1e5) N m s/rad,
sigma2 = 0.4 N m s/rad, T_c = 1 N m, T_s = 1.5 N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

FrictionMode = Literal["lugre", "paper", "none"]
FRICTION_MODES = ("lugre", "paper", "none")
#: Accepted parameter ranges, (low, high) inclusive. They keep every intermediate finite in double
#: precision: g = T/sigma0 stays within [1e-21, 1e12] rad, so z_ss, exp(-|v| h / g) and T_f are finite
#: (without them, e.g. T_c = 1e-320 makes g underflow to 0 and the torques NaN).
PARAMETER_RANGES = {
    "sigma0": (1e-6, 1e12),
    "sigma1": (0.0, 1e12),
    "sigma2": (0.0, 1e12),
    "coulomb": (1e-9, 1e6),
    "stiction": (1e-9, 1e6),
    "stribeck_velocity": (1e-6, 10.0),
}
#: sub-steps whose coefficients :func:`friction_series` computes at once (bounds its scratch memory).
SUBSTEP_BLOCK = 32_768


class FieldValueError(ValueError):
    """A value out of range: ``field`` names it and the message starts with ``"<field>: "``."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.reason = message


class FrictionParameterError(FieldValueError):
    """A friction parameter is out of range."""


@dataclass(frozen=True)
class FrictionParameters:
    """LuGre parameters (eq. 6) and the friction mode, SI rotational units.

    Attributes:
        mode: ``lugre`` (the deterministic ODE), ``paper`` (LuGre plus a random bristle state
            below v_s) or ``none`` (no friction torque).
        sigma0: bristle stiffness, N m/rad.
        sigma1: bristle damping, N m s/rad.
        sigma2: viscous coefficient, N m s/rad.
        coulomb: Coulomb torque T_c, N m.
        stiction: stiction torque T_s >= T_c, N m.
        stribeck_velocity: theta_dot_e, rad/s; ``None`` means the scenario's v_s.

    Ranges (:data:`PARAMETER_RANGES`) are checked by :meth:`check`, which :class:`LuGre` and the
    scenario call.
        bristle_range: ``paper`` mode: the drawn z lies in [-r g, r g], 0 <= r <= 1.
    """

    mode: FrictionMode = "lugre"
    sigma0: float = 1e5
    sigma1: float = math.sqrt(1e5)
    sigma2: float = 0.4
    coulomb: float = 1.0
    stiction: float = 1.5
    stribeck_velocity: float | None = None
    bristle_range: float = 1.0

    def check(self) -> None:
        """Raise :class:`FrictionParameterError` naming the first parameter out of range."""
        if self.mode not in FRICTION_MODES:
            raise FrictionParameterError("mode", f"must be one of {', '.join(FRICTION_MODES)}, got {self.mode!r}")
        for name, (low, high) in PARAMETER_RANGES.items():
            value = getattr(self, name)
            if name == "stribeck_velocity" and value is None:
                continue
            if not _finite(value) or not low <= value <= high:
                raise FrictionParameterError(name, f"must be a finite number in [{low:g}, {high:g}], got {value!r}")
        if self.stiction < self.coulomb:
            raise FrictionParameterError("stiction", f"must be >= coulomb ({self.coulomb}), got {self.stiction!r}")
        if not _finite(self.bristle_range) or not 0.0 <= self.bristle_range <= 1.0:
            raise FrictionParameterError("bristle_range", f"must be in [0, 1], got {self.bristle_range!r}")


def _finite(value) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool) and math.isfinite(value)


class LuGre:
    """Vectorised LuGre model (eq. 6) for a fixed parameter set and Stribeck velocity."""

    def __init__(self, parameters: FrictionParameters, stribeck_velocity: float):
        parameters.check()
        self.parameters = parameters
        self.stribeck_velocity = float(
            parameters.stribeck_velocity if parameters.stribeck_velocity is not None else stribeck_velocity
        )

    def bristle_limit(self, velocity):
        """g(theta_dot) (rad): the steady-state bristle deflection magnitude (eq. 6)."""
        p = self.parameters
        ratio = np.asarray(velocity) / self.stribeck_velocity
        return (p.coulomb + (p.stiction - p.coulomb) * np.exp(-ratio * ratio)) / p.sigma0

    def steady_state(self, velocity):
        """The Stribeck curve T_ss(theta_dot) (N m): friction once dz/dt = 0."""
        velocity = np.asarray(velocity, dtype=float)
        return np.sign(velocity) * self.parameters.sigma0 * self.bristle_limit(velocity) + self.parameters.sigma2 * velocity

    def derivative(self, z, velocity):
        """dz/dt (rad/s) of eq. 6."""
        return velocity - np.abs(velocity) * z / self.bristle_limit(velocity)

    def torque(self, z, velocity):
        """T_f = sigma0 z + sigma1 dz/dt + sigma2 theta_dot (N m), eq. 6."""
        p = self.parameters
        return p.sigma0 * z + p.sigma1 * self.derivative(z, velocity) + p.sigma2 * velocity

    def step_coefficients(self, velocity, duration: float):
        """(a, b) with z(t + h) = a z(t) + b exactly, for theta_dot held over h = ``duration``."""
        limit = self.bristle_limit(velocity)
        decay = np.exp(-np.abs(velocity) * duration / limit)
        return decay, np.sign(velocity) * limit * (1.0 - decay)

    def step(self, z, velocity, duration: float):
        """The exact update z <- z_ss + (z - z_ss) exp(-|theta_dot| h / g) for held theta_dot."""
        decay, offset = self.step_coefficients(velocity, duration)
        return decay * z + offset


def friction_series(
    dq: np.ndarray,
    period: float,
    parameters: FrictionParameters,
    stribeck_velocity: float,
    *,
    substeps: int = 1,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Friction torque and bristle state at every control sample of a joint-rate series.

    ``dq`` (N, n) holds the joint rates at the samples ``t_k = k * period``; between two samples the
    rate ramps linearly (the constant acceleration the torques use), and the LuGre state is advanced
    with ``substeps`` exact updates per period, each holding the rate at the sub-step's midpoint.
    The bristles start relaxed (z = 0). Returns ``(T_f, z)``, both (N, n).
    """
    dq = np.asarray(dq, dtype=float)
    if parameters.mode == "none":
        parameters.check()
        return np.zeros_like(dq), np.zeros_like(dq)
    lugre = LuGre(parameters, stribeck_velocity)
    samples, joints = dq.shape
    crawling = redrawn = None
    if parameters.mode == "paper":
        # one draw per (sample, joint) whatever the mask, so the stream does not depend on the motion
        draws = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(samples, joints))
        crawling = np.abs(dq) < lugre.stribeck_velocity
        redrawn = parameters.bristle_range * lugre.bristle_limit(dq) * draws
    z = np.zeros((samples, joints))
    state = np.zeros(joints)
    if crawling is not None:
        state = np.where(crawling[0], redrawn[0], state)
    z[0] = state
    fractions = (np.arange(substeps) + 0.5) / substeps
    # Periods are processed in blocks so the (periods x sub-steps x joints) coefficient arrays stay
    # a few MB whatever the run length.
    block = max(1, SUBSTEP_BLOCK // substeps)
    for begin in range(1, samples, block):
        end = min(begin + block, samples)
        # midpoint rates of every sub-step of periods (k-1, k], k in [begin, end): (periods, S, n)
        start, change = dq[begin - 1:end - 1, None, :], (dq[begin:end] - dq[begin - 1:end - 1])[:, None, :]
        decay, offset = lugre.step_coefficients(start + fractions[None, :, None] * change, period / substeps)
        gain, bias = _compose(decay, offset)
        # The recurrence across periods is sequential but only n wide: a plain loop.
        for i, k in enumerate(range(begin, end)):
            state = gain[i] * state + bias[i]
            if crawling is not None:
                state = np.where(crawling[k], redrawn[k], state)
            z[k] = state
    return lugre.torque(z, dq), z


def _compose(decay: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fold S affine sub-steps z <- a_j z + b_j (axis 1) into one, z <- A z + B, per period.

    A = prod_j a_j and B = sum_j b_j prod_{i>j} a_i, with the products as a reversed cumulative
    product (no division, so a fully relaxed sub-step, a_j -> 0, is exact too).
    """
    tail = np.cumprod(decay[:, ::-1, :], axis=1)[:, ::-1, :]  # prod_{i>=j} a_i
    after = np.ones_like(decay)
    after[:, :-1, :] = tail[:, 1:, :]  # prod_{i>j} a_i
    return tail[:, 0, :], np.einsum("psn,psn->pn", offset, after)
