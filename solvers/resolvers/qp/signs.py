"""Sign policies: which side sigma_i in {-1, +1} of the non-convex floor |theta_dot_i| >= v_s.

The floor is the union of two half-lines; fixing sigma_i turns it into the convex constraint
sigma_i theta_dot_i >= v_s (1 + margin). Policies:

* ``keep``: the sign of theta_dot_now,i when |theta_dot_now,i| >= v_s (a joint that is
  already clear of the band stays on its side: no reversal through zero), otherwise the sign of
  the particular solution (J^+ x_dot)_i, and +1 when that is ~0.
* ``interval`` (default): the signs of a band-free interval of ker J, chosen for continuity
  (:mod:`.intervals`); with a null space other than a line, or no band-free interval, ``keep``.
* ``preview``: the null-space motion chosen by looking ahead along the path (:mod:`.preview`),
  when the caller gives a preview (the simulator); otherwise exactly ``interval``.
* ``plan``: the null-space motion of a plan made for the whole manoeuvre (:mod:`.planned`,
  :mod:`solvers.planning`), when the caller follows one; otherwise exactly ``interval``.
"""

from __future__ import annotations

import numpy as np

from ...parameters.qp import SIGN_POLICIES

#: |x| below this fraction of v_s counts as "~0" when reading a sign.
ZERO_FRACTION = 1e-6


def keep_signs(dq_now: np.ndarray, particular: np.ndarray, stribeck_velocity: float,
               zero_fraction: float = ZERO_FRACTION) -> np.ndarray:
    """sigma (n,) of +-1.0 by the ``keep`` policy (module docstring).

    The reference of ``solvers._native.keep_signs``, the policy the compiled fast lane applies
    (solvers/native/qp_line.cpp); the tests compare the two.
    """
    zero = zero_fraction * stribeck_velocity
    return np.array([
        (1.0 if now > 0.0 else -1.0) if abs(now) >= stribeck_velocity
        else (1.0 if ref > 0.0 else -1.0) if abs(ref) > zero else 1.0
        for now, ref in zip(dq_now.tolist(), particular.tolist())
    ])


def choose_signs(policy: str, dq_now: np.ndarray, particular: np.ndarray, stribeck_velocity: float) -> np.ndarray:
    """sigma (n,) of +-1.0 for ``policy`` (one of :data:`SIGN_POLICIES`); ``particular`` is J^+ x_dot
    (rad/s). Every policy starts from ``keep``'s signs: ``interval``, ``preview`` and ``plan`` replace
    them where a band-free interval or a plan decides (:mod:`.intervals`, :mod:`.preview`, :mod:`.planned`)."""
    if policy not in SIGN_POLICIES:
        raise ValueError(f"sign_policy: unknown policy {policy!r}; choose one of {', '.join(SIGN_POLICIES)}")
    return keep_signs(dq_now, particular, stribeck_velocity)
