"""The damped SVD pseudo-inverse (solvers/linalg.py): Moore-Penrose identities, damping, projector."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.linalg import (
    MAX_DAMPING,
    SINGULAR_THRESHOLD,
    damping_for,
    pseudoinverse,
    vector_norm,
)

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


def matrix_with_singular_values(rng, rows, cols, sigma):
    """U diag(sigma) V^T with random orthogonal U, V: a Jacobian whose spectrum is known exactly."""
    u, _ = np.linalg.qr(rng.normal(size=(rows, rows)))
    v, _ = np.linalg.qr(rng.normal(size=(cols, cols)))
    s = np.zeros((rows, cols))
    s[: len(sigma), : len(sigma)] = np.diag(sigma)
    return u @ s @ v.T


def well_conditioned(rng, rows=6, cols=7):
    sigma = np.sort(rng.uniform(2 * SINGULAR_THRESHOLD, 10.0, min(rows, cols)))[::-1]
    return matrix_with_singular_values(rng, rows, cols, sigma)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, rows=st.sampled_from([3, 6]))
def test_moore_penrose_identities_when_undamped(seed, rows):
    rng = np.random.default_rng(seed)
    jac = well_conditioned(rng, rows, 7)
    pinv = pseudoinverse(jac)
    x = pinv.matrix
    assert pinv.damping == 0.0
    assert np.allclose(jac @ x @ jac, jac, atol=1e-10)
    assert np.allclose(x @ jac @ x, x, atol=1e-10)
    assert np.allclose((jac @ x).T, jac @ x, atol=1e-10)
    assert np.allclose((x @ jac).T, x @ jac, atol=1e-10)
    assert np.allclose(x, np.linalg.pinv(jac), atol=1e-10)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, damped=st.booleans())
def test_null_projector_is_exact_even_when_damped(seed, damped):
    rng = np.random.default_rng(seed)
    sigma = np.array([5.0, 3.0, 2.0, 1.0, 0.5, 1e-4 if damped else 0.3])
    jac = matrix_with_singular_values(rng, 6, 7, sigma)
    pinv = pseudoinverse(jac)
    assert pinv.damped == damped
    basis = pinv.null_basis
    assert basis.shape == (7, 1)
    assert np.allclose(basis.T @ basis, np.eye(1), atol=1e-12)
    assert np.linalg.norm(jac @ basis) < 1e-12
    g = rng.normal(size=7) * 1e6
    projected = pinv.null_projection(g)
    assert np.linalg.norm(jac @ projected) <= 1e-12 * np.linalg.norm(g)
    # The projector of eq. 8 built from the undamped Moore-Penrose inverse, independently.
    exact = np.eye(7) - np.linalg.pinv(jac, rcond=1e-15) @ jac
    assert np.allclose(projected, exact @ g, atol=1e-9 * np.linalg.norm(g))


def test_null_projection_of_a_multidimensional_kernel():
    rng = np.random.default_rng(3)
    jac = well_conditioned(rng, 3, 7)
    pinv = pseudoinverse(jac)
    assert pinv.null_vector is None and pinv.null_basis.shape == (7, 4)
    g = rng.normal(size=7)
    assert np.allclose(pinv.null_projection(g), (np.eye(7) - np.linalg.pinv(jac) @ jac) @ g, atol=1e-12)


def test_damping_schedule_is_continuous_and_bounded():
    assert damping_for(SINGULAR_THRESHOLD, SINGULAR_THRESHOLD, MAX_DAMPING) == 0.0
    assert damping_for(0.0, SINGULAR_THRESHOLD, MAX_DAMPING) == pytest.approx(MAX_DAMPING**2)
    below = [damping_for(s, SINGULAR_THRESHOLD, MAX_DAMPING) for s in np.linspace(0.0, SINGULAR_THRESHOLD, 50)]
    assert all(a >= b for a, b in zip(below, below[1:])), "damping must fall as sigma_min rises"


def test_pseudoinverse_is_continuous_across_the_damping_threshold():
    rng = np.random.default_rng(11)
    shape_u, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    shape_v, _ = np.linalg.qr(rng.normal(size=(7, 7)))

    def at(sigma_min):
        s = np.zeros((6, 7))
        s[:6, :6] = np.diag([4.0, 3.0, 2.0, 1.0, 0.5, sigma_min])
        return pseudoinverse(shape_u @ s @ shape_v.T)

    eps = 1e-9
    above, below = at(SINGULAR_THRESHOLD + eps), at(SINGULAR_THRESHOLD - eps)
    assert above.damping == 0.0 and below.damping > 0.0
    assert np.linalg.norm(above.matrix - below.matrix) < 1e-5


def test_damped_particular_solution_is_bounded_at_a_singularity():
    """|J^+ x| <= |x| / (2 mu_max) whatever the direction, where an undamped inverse would blow up."""
    rng = np.random.default_rng(5)
    jac = matrix_with_singular_values(rng, 6, 7, np.array([5.0, 3.0, 2.0, 1.0, 0.5, 0.0]))
    pinv = pseudoinverse(jac)
    assert pinv.sigma_min < 1e-12 and pinv.damping == pytest.approx(MAX_DAMPING)
    for _ in range(50):
        x = rng.normal(size=6)
        assert np.linalg.norm(pinv.apply(x)) <= np.linalg.norm(x) / (2 * MAX_DAMPING) * (1 + 1e-12)


def test_apply_equals_the_matrix_and_singular_values_match_numpy():
    rng = np.random.default_rng(8)
    jac = rng.normal(size=(6, 7))
    pinv = pseudoinverse(jac)
    x = rng.normal(size=6)
    assert np.allclose(pinv.apply(x), pinv.matrix @ x, atol=1e-13)
    assert np.allclose(pinv.singular_values, np.linalg.svd(jac, compute_uv=False), atol=1e-13)
    assert pinv.sigma_min == pytest.approx(np.linalg.svd(jac, compute_uv=False)[-1], rel=1e-12)


def test_disabled_damping_truncates_instead_of_dividing_by_zero():
    jac = np.random.default_rng(9).normal(size=(6, 7))
    jac[5] = 0.0  # an exactly zero singular value
    pinv = pseudoinverse(jac, singular_threshold=0.0)
    assert pinv.sigma_min == 0.0 and pinv.damping == 0.0
    assert np.allclose(pinv.matrix, np.linalg.pinv(jac), atol=1e-12)


def test_tall_jacobian_gives_least_squares():
    rng = np.random.default_rng(4)
    jac = rng.normal(size=(6, 3))
    pinv = pseudoinverse(jac)
    assert pinv.null_basis.shape == (3, 0)
    assert np.allclose(pinv.matrix, np.linalg.pinv(jac), atol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_jacobian_raises(bad):
    jac = np.ones((6, 7))
    jac[2, 3] = bad
    with pytest.raises(np.linalg.LinAlgError):
        pseudoinverse(jac)


def test_vector_norm_does_not_overflow_or_underflow():
    assert vector_norm(np.full(7, 1e300)) == pytest.approx(np.sqrt(7) * 1e300)
    assert vector_norm(np.full(7, 1e-300)) == pytest.approx(np.sqrt(7) * 1e-300)


@settings(max_examples=60, deadline=None)
@given(seed=SEEDS, rows=st.sampled_from([3, 6, 7]), sigma_min=st.sampled_from([0.0, 1e-8, 5e-3, 2e-2, 0.5]))
def test_one_call_minimum_norm_solution_equals_the_svd_path(seed, rows, sigma_min):
    """minimum_norm_solution (QR route when well conditioned) gives what pseudoinverse + apply give,
    damped or not, with the same kernel, singular values and (lazily derived) J^+."""
    from solvers.linalg import minimum_norm_solution

    rng = np.random.default_rng(seed)
    sigma = np.append(np.sort(rng.uniform(0.1, 10.0, rows - 1))[::-1], sigma_min)
    jac = matrix_with_singular_values(rng, rows, 7, sigma)
    twist = rng.normal(size=rows)
    fast, particular = minimum_norm_solution(jac, twist)
    slow = pseudoinverse(jac)
    assert fast.damping == slow.damping and fast.sigma_min == pytest.approx(slow.sigma_min, rel=1e-9, abs=1e-15)
    scale = np.linalg.norm(slow.apply(twist)) + 1.0
    assert np.allclose(particular, slow.apply(twist), atol=1e-10 * scale)
    assert np.allclose(fast.singular_values, slow.singular_values, atol=1e-12 * sigma[0])
    assert np.allclose(fast.matrix, slow.matrix, atol=1e-9 * np.abs(slow.matrix).max())
    g = rng.normal(size=7)
    assert np.allclose(fast.null_projection(g), slow.null_projection(g), atol=1e-10)
    if slow.damping == 0.0:
        assert np.linalg.norm(jac @ particular - twist) <= 1e-10 * np.linalg.norm(twist)


def test_one_call_path_keeps_the_null_vector_of_the_paper_task(paper_model):
    from solvers.linalg import minimum_norm_solution
    from tests.conftest import PAPER_Q0

    jac = paper_model.generalized_jacobian(paper_model.configuration(PAPER_Q0))
    pinv, _ = minimum_norm_solution(jac, np.ones(6))
    assert pinv.null_vector is not None and pinv._svd_factors is None, "QR route expected"
    assert np.linalg.norm(jac @ pinv.null_vector) < 1e-13 and np.isclose(np.linalg.norm(pinv.null_vector), 1.0)
    # U_r from the lazily computed SVD: the SVD's left singular vectors up to sign
    assert np.allclose(np.abs(pinv.left_t @ pseudoinverse(jac).left_t.T), np.eye(6), atol=1e-10)
