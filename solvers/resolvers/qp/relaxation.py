"""Bounded task relaxation: a small, stated task error instead of a joint in the Stribeck band.

Where no band-free theta_dot meets the task exactly within this call's reach (no band-free z in
the slew window along ker J, inside the joint limits' box), the ``interval`` and ``preview``
policies answer with some joints in the band (floor slack). With ``task_tolerance`` = e set,
the QP first looks for a theta_dot off the task's solution line:

    minimise   |J theta_dot - x_dot|^2 + mu^2 |theta_dot - theta_dot_exact|^2
    s.t.       sigma_i theta_dot_i >= f              (every joint clear: f = v_s (1 + margin))
               |theta_dot_i - theta_dot_now,i| <= a_max h   (the same slew bound, when known)
               lower_i <= theta_dot_i <= upper_i     (the joint limits' box)

for each sign pattern sigma that keeps the sides of the joints already clear in the exact answer
theta_dot_exact and tries both sides for the others (at most MAX_TRIED_JOINTS of them), by
bounded least squares (scipy's ``lsq_linear``, exact for this convex problem). mu = PULL is
small: the answer is the least task error, pulled towards the exact answer only where the error
does not care (the components along ker J). The answer with the least task error is taken if
that error is at most e; otherwise the exact answer stands (joints in the band, as before).

Leaving a relaxation is slewed too: while theta_dot_now is off the task's solution line by more
than one call's reach, the answer is the same least squares without the floors
(:func:`returning_velocity`), so the task error shrinks at the slew bound instead of the off-line
part vanishing in one step (a velocity jump); where that way back would leave an error beyond
the tolerance (a measured theta_dot_now far off the task, on the servo plant), the exact answer
stands. No answer of the QP has a task error beyond ``task_tolerance``.

Not applied while the ``preview`` policy follows a plan between two plans (a call period shorter
than its step, e.g. 1 kHz): relaxed steps and plan-following steps then alternate from one call
to the next. At such periods with ``interval`` it applies, at a cost in torque variation the
README reports.

The error e is ||J theta_dot - x_dot|| in the twist's own mixed units (m/s and rad/s, inertial
frame), the same norm as ``task_residual``. A relaxed answer is ``degraded``, its details'
``stage`` is ``relaxed`` and ``task_slack_norm`` the error; in a simulation the pose feedback
(CLIK) corrects the drift it leaves. Off by default (``task_tolerance`` None).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

#: The weight mu of |theta_dot - theta_dot_exact|^2 against the task error (m per rad: J's scale).
PULL = 1e-3
#: Joints below the floor in the exact answer whose two sides are both tried (2^k patterns);
#: beyond that many, each keeps the side of its exact velocity.
MAX_TRIED_JOINTS = 3


def relaxed_velocity(jacobian: np.ndarray, twist: np.ndarray, exact: np.ndarray, current: np.ndarray,
                     lower: np.ndarray, upper: np.ndarray, floor: float, reach: float, tolerance: float):
    """The relaxed theta_dot of the module docstring and its task error, or None when no sign
    pattern clears every joint within ``tolerance``.

    ``exact`` the exact answer theta_dot_exact (rad/s), ``current`` theta_dot_now, ``lower`` /
    ``upper`` the speed bounds, ``floor`` f, ``reach`` a_max h (inf: no slew bound).
    """
    if math.isfinite(reach):
        lower, upper = np.maximum(lower, current - reach), np.minimum(upper, current + reach)
    tried = [i for i in range(exact.shape[0]) if abs(exact[i]) < floor][:MAX_TRIED_JOINTS]
    base = np.where(exact >= 0.0, 1.0, -1.0)
    best = None
    for sides in itertools.product((1.0, -1.0), repeat=len(tried)):
        signs = base.copy()
        signs[tried] = sides
        lo = np.where(signs > 0.0, np.maximum(lower, floor), lower)
        hi = np.where(signs > 0.0, upper, np.minimum(upper, -floor))
        if np.any(lo > hi):
            continue
        dq, error = _least_squares(jacobian, twist, exact, lo, hi)
        if error <= tolerance and (best is None or error < best[1]):
            best = (dq, error)
    return best


def returning_velocity(jacobian: np.ndarray, twist: np.ndarray, exact: np.ndarray, current: np.ndarray,
                       lower: np.ndarray, upper: np.ndarray, reach: float):
    """theta_dot back towards the task from an off-line theta_dot_now at the slew bound: the least
    squares of the module docstring without the floors, within ``reach`` of ``current`` and the
    box; ``(theta_dot, task error)``."""
    lo, hi = np.maximum(lower, current - reach), np.minimum(upper, current + reach)
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)  # a box the slew cannot reach: its nearest face
    return _least_squares(jacobian, twist, exact, lo, hi)


def objective(dq: np.ndarray, error: float, exact: np.ndarray, stribeck_velocity: float) -> float:
    """The least squares' value at ``dq`` in units of v_s (the QP details' ``objective``)."""
    return float(error ** 2 + (PULL * np.linalg.norm(dq - exact)) ** 2) / stribeck_velocity ** 2


def _least_squares(jacobian, twist, exact, lo, hi):
    """min |J x - x_dot|^2 + PULL^2 |x - exact|^2 over lo <= x <= hi: ``(x, |J x - x_dot|)``."""
    from scipy.optimize import lsq_linear  # on first use: a large import, and only a relaxed step needs it

    system = np.vstack([jacobian, PULL * np.eye(exact.shape[0])])
    solution = lsq_linear(system, np.concatenate([twist, PULL * exact]), bounds=_strict(lo, hi), method="bvls")
    dq = np.clip(solution.x, lo, hi)
    return dq, float(np.linalg.norm(jacobian @ dq - twist))


def _strict(lo: np.ndarray, hi: np.ndarray):
    """Bounds for lsq_linear, which needs lo < hi: a pinned variable (lo == hi, e.g. a speed limit
    equal to the floor) gets the next float above as its upper bound (the answer is clipped back)."""
    return lo, np.maximum(hi, np.nextafter(lo, np.inf))
