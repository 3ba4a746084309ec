"""SVD-based (and, near singularities, damped) pseudo-inverse of a task Jacobian.

For ``J = U diag(sigma) V^T`` (m x n, m <= n) the pseudo-inverse used everywhere is

    J^+ = V diag(sigma_i / (sigma_i^2 + mu^2)) U^T,

with the damping ``mu`` zero while ``sigma_min >= singular_threshold`` and, below it, the
Nakamura-Hanafusa schedule ``mu^2 = (1 - (sigma_min / eps)^2) mu_max^2``, which is continuous in
``sigma_min`` and bounds ``|J^+ x_dot|`` by ``|x_dot| / (2 mu_max)`` at the singularity. The null-space
projector is always the exact one, ``I - V_r V_r^T`` with ``V_r`` the right singular vectors of the
``r = m`` largest singular values, so the homogeneous term of eq. 8 never disturbs the task even
when the particular solution is damped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

#: sigma_min below which damping starts (J* rows mix m/s and rad/s per rad/s; ~1e-2 is well inside
#: the paper arm's workspace, whose sigma_min is ~0.7 at the initial pose).
SINGULAR_THRESHOLD = 1e-2
#: damping at an exact singularity, mu_max.
MAX_DAMPING = 1e-2


@dataclass(frozen=True)
class Pseudoinverse:
    """J^+ (n, m), an orthonormal null-space basis (n, n - m), and how it was obtained."""

    matrix: np.ndarray
    null_basis: np.ndarray
    sigma_min: float
    damping: float

    @property
    def damped(self) -> bool:
        return self.damping > 0.0

    def null_projection(self, vector: np.ndarray) -> np.ndarray:
        """(I - J^+ J) vector, using the exact projector onto ker J."""
        return self.null_basis @ (self.null_basis.T @ vector)


def pseudoinverse(
    jacobian: np.ndarray,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> Pseudoinverse:
    """SVD pseudo-inverse of a wide (m <= n) Jacobian, damped near singularities."""
    rows, cols = jacobian.shape
    u, sigma, vt, info = lapack.dgesvd(jacobian, compute_uv=1, full_matrices=1)
    if info != 0 or not np.all(np.isfinite(sigma)):
        raise np.linalg.LinAlgError("SVD of the Jacobian did not converge")
    sigma_min = float(sigma[-1]) if rows <= cols else 0.0
    damping_sq = 0.0
    if sigma_min < singular_threshold:
        damping_sq = (1.0 - (sigma_min / singular_threshold) ** 2) * max_damping**2
    inv_sigma = sigma / (sigma * sigma + damping_sq) if damping_sq else 1.0 / sigma
    rank = min(rows, cols)
    matrix = (vt[:rank].T * inv_sigma) @ u[:, :rank].T
    return Pseudoinverse(
        matrix=matrix,
        null_basis=vt[rank:].T,
        sigma_min=sigma_min,
        damping=float(np.sqrt(damping_sq)),
    )
