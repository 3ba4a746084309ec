"""What a plan minimises: time below v_s first, torque priced and bounded, speed as a regulariser.

Over a candidate's whole history, with the sums over the samples (or steps) the simulator's
metrics use (:mod:`solvers.simulation.metrics`: window [t1, t2]; a step is two consecutive
samples inside it):

    J = B + lambda V + mu E + SPEED_WEIGHT S + INFEASIBLE F

* B: joint-samples in the band, #{(i, k in window) : |theta_dot_k,i| < v_s (1 - 1e-6)}: the
  numerator of ``low_speed_fraction``, the quantity to minimise;
* V: the torque variation sum_{steps} sum_i |tau_k,i - tau_k-1,i|, N m, with tau the drive torque
  without friction (:mod:`.states`; friction adds a few N m per sign change on this plant);
* E: the peak excess sum_{k in window} max(0, max_i |tau_k,i| - P), N m, P the peak bound;
* S: sum over every sample of sum_i (theta_dot_k,i / b_i)^2, b_i the joint's velocity limit: the
  QP's tracking term's role (without it a search drifts to the speed limits, where the limits
  then hold joints), SPEED_WEIGHT = 1e-3, so S adds at most 1e-3 n per sample;
* F: the samples at which no command keeps the bounds of every step (:mod:`.windows`: the slew
  bound, or the joint limits' box along ker J, empty where the task needs more than the limits
  allow), INFEASIBLE = 1e3 each: such children exist only where all of their parent's break them.

The prices are relative to the plain pinv motion of the same scenario (V_0, P_0: its torque
variation and peak over the window, :mod:`.planner`): lambda = c / V_0 (c joint-samples for as
much variation as the whole pinv motion has, c from :data:`solvers.parameters.planning.TORQUE_PRICES`) and
mu = PEAK_PRICE / P_0. With torque bounds (``torque_ratio`` r) P = r P_0 and a plan is within
them when its peak <= r P_0 and its variation <= r V_0; the planner tries the prices in rising
order and keeps the first plan within the bounds, so torque is the tie-breaker among equally
short times in the band at the lowest price and a bound, not a goal, above it. Every term is
bounded per sample (B by n, S by 1e-3 n within the speed limits, V and E by the torques of an
acceleration of at most a_max in every joint, F by 1): the bounds are constraints, kept by the
children generated (:mod:`.windows`), F only ranks the rare states where none can keep them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Weight of S (module docstring).
SPEED_WEIGHT = 1e-3
#: Joint-samples per P_0 of peak excess (mu = PEAK_PRICE / P_0).
PEAK_PRICE = 10.0
#: Cost of one sample whose box along ker J is empty.
INFEASIBLE = 1e3


@dataclass(frozen=True)
class Prices:
    """lambda (per N m of variation), mu (per N m of peak excess) and the peak bound P (N m, inf
    for none)."""

    variation: float
    excess: float
    peak: float


@dataclass(frozen=True)
class Terms:
    """The running sums B, V, E, S, F of candidates (or children): arrays of one shape."""

    band: np.ndarray
    variation: np.ndarray
    excess: np.ndarray
    speed: np.ndarray
    infeasible: np.ndarray

    @classmethod
    def zeros(cls, shape) -> Terms:
        return cls(*(np.zeros(shape) for _ in range(5)))

    def total(self, prices: Prices) -> np.ndarray:
        """J of the module docstring."""
        return (self.band + prices.variation * self.variation + prices.excess * self.excess
                + SPEED_WEIGHT * self.speed + INFEASIBLE * self.infeasible)

    def take(self, index) -> Terms:
        return Terms(*(values[index] for values in (self.band, self.variation, self.excess, self.speed,
                                                    self.infeasible)))


def stage_terms(commands: np.ndarray, torques: np.ndarray, previous_torques: np.ndarray, floors: np.ndarray,
                speed_limits: np.ndarray, peak: float, in_window: bool, window_step: bool,
                infeasible: np.ndarray) -> Terms:
    """One sample's increments of B, V, E, S, F for children (B, G): their commands and torques
    (B, G, n), their parents' torques (B, n), each joint's floor and speed limit (n,), the peak
    bound (N m), whether the sample is in the window and the step into it a window step, and the
    parents none of whose children keeps the bounds (B,)."""
    shape = commands.shape[:2]
    zero = np.zeros(shape)
    band = (np.abs(commands) < floors).sum(axis=2).astype(float) if in_window else zero
    variation = np.abs(torques - previous_torques[:, None, :]).sum(axis=2) if window_step else zero
    excess = np.maximum(np.abs(torques).max(axis=2) - peak, 0.0) if in_window else zero
    scale = np.where(np.isfinite(speed_limits) & (speed_limits > 0.0), 1.0 / np.where(speed_limits > 0.0,
                                                                                     speed_limits, 1.0), 0.0)
    speed = ((commands * scale) ** 2).sum(axis=2)
    return Terms(band, variation, excess, speed, np.broadcast_to(infeasible[:, None], shape).astype(float))
