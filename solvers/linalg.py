"""SVD-based (and, near singularities, damped) pseudo-inverse of a task Jacobian.

For ``J = U diag(sigma) V^T`` (m x n, rank r = min(m, n)) the pseudo-inverse used everywhere is

    J^+ = V_r diag(sigma_i / (sigma_i^2 + mu^2)) U_r^T,

with the damping ``mu`` zero while ``sigma_min >= singular_threshold`` and, below it, the
Nakamura-Hanafusa schedule ``mu^2 = (1 - (sigma_min / eps)^2) mu_max^2``, which is continuous in
``sigma_min`` (mu = 0 at sigma_min = eps) and bounds ``|J^+ x_dot|`` by ``|x_dot| / (2 mu_max)`` at
the singularity. Undamped, this is the Moore-Penrose inverse (J J^+ J = J, J^+ J J^+ = J^+, both
products symmetric). The null-space projector is always the exact one, ``I - V_r V_r^T``, built
from the right singular vectors of the ``r`` largest singular values, so the homogeneous term of
eq. 8 never disturbs the task even when the particular solution is damped.

Speed: the matrices are tiny (6 x 7), so the cost is call overhead, not arithmetic. The SVD is
one direct LAPACK ``dgesvd`` call on ``J^T`` (a Fortran-ordered view of the C-ordered Jacobian:
no copy), about half the time of ``numpy.linalg.svd``.
"""

from __future__ import annotations

import math
import threading

import numpy as np
from scipy.linalg import blas, lapack

#: sigma_min below which damping starts (J* rows mix m/s and rad/s per rad/s; ~1e-2 is well inside
#: the paper arm's workspace, whose sigma_min is ~0.7 at the initial pose).
SINGULAR_THRESHOLD = 1e-2
#: damping at an exact singularity, mu_max.
MAX_DAMPING = 1e-2

_dgesvd = lapack.dgesvd
_dgelss = lapack.dgelss
_isfinite = math.isfinite
#: Euclidean norm of a vector without overflow or underflow (BLAS dnrm2 scales), and ~4x
#: cheaper than numpy.linalg.norm on a 7-vector.
vector_norm = blas.dnrm2


class Pseudoinverse:
    """J^+ (n, m), an orthonormal null-space basis (n, n - r), and how they were obtained.

    Stored as its SVD factors, ``J^+ = right diag(inverse_sigma) left_t``; :attr:`matrix`,
    :attr:`null_basis` and, after :func:`minimum_norm_solution`, the left singular vectors are
    formed on first use only: the resolvers need ``J^+ x_dot`` and the projection
    (:meth:`null_projection`), and at this size every avoided numpy call is a measurable share of a
    step.

    Attributes:
        matrix: the (damped when ``damping > 0``) pseudo-inverse J^+, (n, m).
        null_basis: orthonormal basis of ker J, (n, n - r); undamped, ``I - J^+ J`` equals
            ``null_basis @ null_basis.T``.
        null_vector: the unit vector spanning ker J when it is one-dimensional, else None.
        sigma_min: smallest of the r = min(m, n) singular values of J.
        damping: mu used (0 when ``sigma_min >= singular_threshold``).
        singular_values: the r singular values, descending.
        right_vectors: all n right singular vectors as columns (n, n); the first r span the row space.
        right_t: the same as rows (V^T, n x n), as LAPACK returns them.
    """

    __slots__ = ("right_t", "rank", "sigma_min", "damping", "singular_values", "null_vector",
                 "_inverse_sigma", "_left_t", "_jacobian", "_matrix")

    def __init__(self, right_t, rank: int, singular_values, sigma_min: float, damping: float,
                 inverse_sigma=None, left_t=None, jacobian=None):
        """``right_t``: V^T (n, n), rows are the right singular vectors. ``inverse_sigma`` None:
        plain 1 / sigma (undamped). ``left_t`` None: U_r^T is derived from ``jacobian`` on first
        use, as diag(1/sigma) V_r^T J^T (undamped only)."""
        self.right_t = right_t
        self.rank = rank
        self.singular_values = singular_values
        self.sigma_min = sigma_min
        self.damping = damping
        self._inverse_sigma = inverse_sigma
        self._left_t = left_t
        self._jacobian = jacobian
        self._matrix = None
        # A one-dimensional kernel (the paper's 6-D task on 7 joints) projects with one dot product.
        self.null_vector = right_t[rank] if right_t.shape[0] == rank + 1 else None

    @property
    def right_vectors(self) -> np.ndarray:
        return self.right_t.T

    @property
    def right(self) -> np.ndarray:
        """The r leading right singular vectors (n, r)."""
        return self.right_t[: self.rank].T

    @property
    def left_t(self) -> np.ndarray:
        """U_r^T (r, m), the transposed leading left singular vectors."""
        if self._left_t is None:  # u_i = J v_i / sigma_i: exact, and accurate since sigma_i >= eps
            self._left_t = (self.right.T @ self._jacobian.T) / self.singular_values[:, None]
        return self._left_t

    @property
    def null_basis(self) -> np.ndarray:
        return self.right_t[self.rank :].T

    @property
    def inverse_sigma(self) -> np.ndarray:
        """The r factors sigma_i / (sigma_i^2 + mu^2) of J^+ (1 / sigma_i when undamped)."""
        if self._inverse_sigma is None:
            self._inverse_sigma = 1.0 / self.singular_values
        return self._inverse_sigma

    @property
    def matrix(self) -> np.ndarray:
        if self._matrix is None:
            self._matrix = (self.right * self.inverse_sigma) @ self.left_t
        return self._matrix

    @property
    def damped(self) -> bool:
        return self.damping > 0.0

    def apply(self, vector: np.ndarray) -> np.ndarray:
        """J^+ vector, without forming J^+."""
        if self._inverse_sigma is None:  # undamped: one division instead of forming 1 / sigma
            return self.right @ ((self.left_t @ vector) / self.singular_values)
        return self.right @ (self._inverse_sigma * (self.left_t @ vector))

    def null_projection(self, vector: np.ndarray) -> np.ndarray:
        """(I - J^+ J) vector, using the exact projector onto ker J."""
        null_vector = self.null_vector
        if null_vector is not None:
            return (null_vector @ vector) * null_vector
        basis = self.null_basis
        return basis @ (basis.T @ vector)

    def __repr__(self) -> str:
        return (
            f"Pseudoinverse(n={self.right_t.shape[0]}, rank={self.rank}, "
            f"sigma_min={self.sigma_min:.3g}, damping={self.damping:.3g})"
        )


def damping_for(sigma_min: float, singular_threshold: float, max_damping: float) -> float:
    """mu^2 of the damping schedule: 0 above the threshold, rising to mu_max^2 at sigma_min = 0."""
    if sigma_min >= singular_threshold:
        return 0.0
    ratio = sigma_min / singular_threshold
    return (1.0 - ratio * ratio) * max_damping * max_damping


def pseudoinverse(
    jacobian: np.ndarray,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> Pseudoinverse:
    """SVD pseudo-inverse of a Jacobian (any shape), damped near singularities.

    Raises ``numpy.linalg.LinAlgError`` when the SVD fails or is not finite (non-finite entries).
    """
    rows, cols = jacobian.shape
    rank = rows if rows <= cols else cols
    # J^T = W diag(sigma) Z^T  <=>  J = Z diag(sigma) W^T: W's columns are J's right singular
    # vectors (n x n, the last n - r span ker J) and Z's columns J's left ones (m x m).
    w, sigma, zt, info = _dgesvd(jacobian.T)  # defaults: full U and V^T (keywords cost 0.3 us)
    if info != 0:
        raise np.linalg.LinAlgError("SVD of the Jacobian did not converge")
    if rank == 0:
        raise np.linalg.LinAlgError(f"empty Jacobian of shape {jacobian.shape}")
    sigma_min = float(sigma[rank - 1])
    if not (sigma_min >= 0.0 and _isfinite(sigma[0])):  # NaN compares false
        raise np.linalg.LinAlgError("SVD of the Jacobian is not finite")
    damping_sq = damping_for(sigma_min, singular_threshold, max_damping)
    if damping_sq > 0.0:
        inverse_sigma = sigma / (sigma * sigma + damping_sq)
    elif sigma_min > 0.0:
        inverse_sigma = None  # 1 / sigma, formed only if asked for
    else:  # exactly rank-deficient with damping disabled: truncate, never divide by zero
        inverse_sigma = np.divide(1.0, sigma, out=np.zeros_like(sigma), where=sigma > 0.0)
    return Pseudoinverse(
        right_t=w.T,
        rank=rank,
        singular_values=sigma,
        sigma_min=sigma_min,
        damping=damping_sq**0.5,
        inverse_sigma=inverse_sigma,
        left_t=zt if rank == rows else zt[:rank],
    )


def minimum_norm_solution(
    jacobian: np.ndarray,
    twist: np.ndarray,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> tuple[Pseudoinverse, np.ndarray]:
    """(:func:`pseudoinverse` of J, J^+ x_dot) in one LAPACK call when J is well conditioned.

    LAPACK ``dgelss`` solves min |x| s.t. min |J x - x_dot| through the SVD and returns the
    singular values and right singular vectors, without forming U. For a wide J (m < n) it is given
    J padded with n - m zero rows, so that all n right singular vectors come back, the kernel
    included (the padding adds zero singular values only; ``cond`` drops them from the solve).
    Near a singularity (sigma_min < ``singular_threshold``, where the damped inverse is needed),
    on any LAPACK trouble, or when the rank is not min(m, n), it falls back to
    :func:`pseudoinverse` and :meth:`Pseudoinverse.apply`: same results, one SVD with U.
    (The workspace passed, 5 n, is dgelss's minimum for an n x n matrix and one right-hand side.)
    """
    rows, cols = jacobian.shape
    rank = rows if rows <= cols else cols
    if 0 < rows < cols:
        padded, rhs = _padding_buffers(rows, cols)
        padded[:rows] = jacobian
        rhs[:rows] = twist
        # overwrite flags 0: LAPACK works on copies, the buffers' zero rows stay zero.
        v_t, solution, sigma, solved_rank, _, info = _dgelss(padded, rhs, _DGELSS_COND, 3 * cols + 2 * cols, 0, 0)
        sigma_min = float(sigma[rank - 1])
        if info == 0 and solved_rank == rank and sigma_min >= singular_threshold and _isfinite(sigma[0]):
            # Non-finite twists are not screened here: they give a non-finite step, which
            # resolve() reports as failed.
            return Pseudoinverse(v_t, rank, sigma[:rank], sigma_min, 0.0, None, None, jacobian), solution
    pinv = pseudoinverse(jacobian, singular_threshold, max_damping)
    return pinv, pinv.apply(twist)


_padding = threading.local()


def _padding_buffers(rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """This thread's (cols x cols) Fortran matrix and (cols,) vector with zero padding rows."""
    key = (rows, cols)
    buffers = getattr(_padding, "buffers", None)
    if buffers is None:
        buffers = _padding.buffers = {}
    pair = buffers.get(key)
    if pair is None:
        pair = buffers[key] = (np.zeros((cols, cols), order="F"), np.zeros(cols))
    return pair


#: dgelss rank cut-off relative to sigma_max: drops the padding's zero singular values (~1e-16
#: sigma_max) and nothing the fast path keeps (it requires sigma_min >= 1e-2, i.e. sigma_max < 1e8).
_DGELSS_COND = 1e-10


