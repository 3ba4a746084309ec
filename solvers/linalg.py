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

Speed: the matrices are tiny (6 x 7), so the cost is call overhead, not arithmetic. Both routes
are one call into the compiled kernel (:mod:`solvers._native`, Eigen):

* :func:`minimum_norm_solution`, the resolvers' route: for a wide J with sigma_min at or above the
  damping threshold (the paper's case almost always), no SVD at all. Householder QR of J^T gives
  J^+ x_dot = Q_1 R^-T x_dot and an exactly orthonormal kernel basis Q_2; the singular values are
  the square roots of the eigenvalues of J J^T = R^T R. Their relative error is about
  eps kappa^2 (kappa = sigma_max / sigma_min), so the route is taken only for kappa <= 1e4 (error
  <= ~1e-8; the paper's J* has kappa of a few) and they are only reported and compared with the
  threshold, never inverted. Anything else takes the SVD route.
* :func:`pseudoinverse`: Eigen's JacobiSVD (full V, thin U).

Both routes are faster than LAPACK's SVD (``dgelss`` through scipy) on the paper's 6x7 J*:
docs/resolvers.md has the times, docs/benchmarks.md the measurements and the command to repeat them.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas

from . import _native

#: sigma_min below which damping starts (J* rows mix m/s and rad/s per rad/s; ~1e-2 is well inside
#: the paper arm's workspace, whose sigma_min is ~0.7 at the initial pose).
SINGULAR_THRESHOLD = 1e-2
#: damping at an exact singularity, mu_max.
MAX_DAMPING = 1e-2



def vector_norm(vector: np.ndarray) -> float:
    """Euclidean norm of a float vector without overflow or underflow: BLAS dnrm2 rescales as it
    sums, where numpy.linalg.norm squares first (|x|^2 overflows for |x| > ~1e154)."""
    return blas.dnrm2(vector)


def _svd_factor(index: int, doc: str) -> property:
    """A read-only property of :class:`Pseudoinverse`: SVD factor ``index`` of (V^T, the J^+ factors
    of the singular values, U_r^T), computed on first use when the QR route built the object."""
    return property(lambda self: self._factors()[index], doc=doc)


class Pseudoinverse:
    """J^+ (n, m), an orthonormal null-space basis (n, n - r), and how they were obtained.

    What the resolvers need (the kernel, sigma_min, the damping) is known on construction; the SVD
    factors (:attr:`right_t`, :attr:`left_t`, :attr:`inverse_sigma`) and :attr:`matrix` are
    computed on first use when the QR route built this object. Undamped, J^+ is the Moore-Penrose
    inverse; damped, ``J^+ = V_r diag(sigma_i / (sigma_i^2 + mu^2)) U_r^T``.

    Attributes:
        matrix: the (damped when ``damping > 0``) pseudo-inverse J^+, (n, m).
        null_basis: orthonormal basis of ker J, (n, n - r); undamped, ``I - J^+ J`` equals
            ``null_basis @ null_basis.T``.
        null_vector: the unit vector spanning ker J when it is one-dimensional, else None.
        sigma_min: smallest of the r = min(m, n) singular values of J.
        damping: mu used (0 when ``sigma_min >= singular_threshold``).
        singular_values: the r singular values, descending.
        right_vectors: all n right singular vectors as columns (n, n); the first r span the row
            space, the rest ker J (the same subspace as ``null_basis``, possibly another basis).
        right_t: the same as rows (V^T, n x n).
    """

    __slots__ = ("rank", "sigma_min", "damping", "singular_values", "null_rows", "null_vector",
                 "_jacobian", "_svd_factors", "_matrix")

    def __init__(self, jacobian, rank: int, singular_values, sigma_min: float, damping: float, null_rows,
                 svd_factors=None):
        """``null_rows``: an orthonormal basis of ker J as rows (n - r, n). ``svd_factors``:
        (V^T, 1/sigma or damped factors, U_r^T), or None to compute them from ``jacobian`` on use."""
        self._jacobian = jacobian
        self.rank = rank
        self.singular_values = singular_values
        self.sigma_min = sigma_min
        self.damping = damping
        self.null_rows = null_rows
        self._svd_factors = svd_factors
        self._matrix = None
        # A one-dimensional kernel (the paper's 6-D task on 7 joints) projects with one dot product.
        self.null_vector = null_rows[0] if null_rows.shape[0] == 1 else None

    @classmethod
    def from_svd(cls, jacobian, factors: tuple) -> "Pseudoinverse":
        """From the kernel's SVD tuple (V^T, sigma, sigma_min, mu, inverse sigma, U_r^T, ...)."""
        right_t, sigma, sigma_min, damping, inverse_sigma, left_t = factors[:6]
        rank = sigma.shape[0]
        return cls(jacobian, rank, sigma, sigma_min, damping, right_t[rank:], (right_t, inverse_sigma, left_t))

    def _factors(self) -> tuple:
        if self._svd_factors is None:  # QR route: undamped by construction
            right_t, _, _, _, inverse_sigma, left_t, _ = _native.pseudoinverse(self._jacobian, None, 0.0, 0.0)
            self._svd_factors = (right_t, inverse_sigma, left_t)
        return self._svd_factors

    right_t = _svd_factor(0, "V^T (n, n): all n right singular vectors as rows.")
    inverse_sigma = _svd_factor(1, "The r factors sigma_i / (sigma_i^2 + mu^2) of J^+ (1 / sigma_i when undamped).")
    left_t = _svd_factor(2, "U_r^T (r, m), the transposed leading left singular vectors.")

    @property
    def right_vectors(self) -> np.ndarray:
        return self.right_t.T

    @property
    def right(self) -> np.ndarray:
        """The r leading right singular vectors (n, r)."""
        return self.right_t[: self.rank].T

    @property
    def null_basis(self) -> np.ndarray:
        return self.null_rows.T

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
        return self.right @ (self.inverse_sigma * (self.left_t @ vector))

    def null_projection(self, vector: np.ndarray) -> np.ndarray:
        """(I - J^+ J) vector, using the exact projector onto ker J."""
        null_vector = self.null_vector
        if null_vector is not None:
            return (null_vector @ vector) * null_vector
        rows = self.null_rows
        return rows.T @ (rows @ vector)

    def __repr__(self) -> str:
        return (
            f"Pseudoinverse(n={self.null_rows.shape[1]}, rank={self.rank}, "
            f"sigma_min={self.sigma_min:.3g}, damping={self.damping:.3g})"
        )


def damping_for(sigma_min: float, singular_threshold: float, max_damping: float) -> float:
    """mu^2 of the damping schedule: 0 above the threshold, rising to mu_max^2 at sigma_min = 0.

    The reference of ``solvers._native.damping_for``, which the compiled pseudo-inverse applies
    (solvers/native/linalg.cpp); the tests compare the two.
    """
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

    Raises ``numpy.linalg.LinAlgError`` when J is empty or not finite.
    """
    jacobian = np.ascontiguousarray(jacobian, dtype=float)
    return Pseudoinverse.from_svd(jacobian, _native.pseudoinverse(jacobian, None, singular_threshold, max_damping))


def minimum_norm_solution(
    jacobian: np.ndarray,
    twist: np.ndarray,
    singular_threshold: float = SINGULAR_THRESHOLD,
    max_damping: float = MAX_DAMPING,
) -> tuple[Pseudoinverse, np.ndarray]:
    """(:func:`pseudoinverse` of J, J^+ x_dot) in one kernel call.

    A wide J with sigma_min >= ``singular_threshold`` takes the QR route (module docstring); a
    near-singular, square or tall J the SVD route, damped as :func:`pseudoinverse`. Non-finite
    twists are not screened here: they give a non-finite step, which resolve() reports as failed.
    Raises ``numpy.linalg.LinAlgError`` when J is empty or not finite, ``ValueError`` when the
    twist's length is not J's row count.
    """
    answer = _native.minimum_norm(jacobian, twist, singular_threshold, max_damping)
    if len(answer) == 4:  # QR route: (kernel rows, sigma, sigma_min, J^+ x_dot)
        null_rows, sigma, sigma_min, particular = answer
        return Pseudoinverse(jacobian, sigma.shape[0], sigma, sigma_min, 0.0, null_rows), particular
    return Pseudoinverse.from_svd(jacobian, answer), answer[6]
