"""solvers._native, the compiled kernel, against independent numpy computations of the same maths.

Each kernel function is checked against numpy/LAPACK formulas written here from the equations
(not from the kernel's code): eq. 4 by a dense solve, the pseudo-inverse by numpy's SVD, eqs. 8-11
with the explicit projector I - J^+ J, the diagnostics by numpy norms. Argument errors must be
Python exceptions naming the argument, never a crash.
"""

from __future__ import annotations

import numpy as np
import pytest

from solvers import _native
from solvers.linalg import MAX_DAMPING, SINGULAR_THRESHOLD, damping_for

from .test_linalg import matrix_with_singular_values

V_S = 3.4906585039886591e-3
BALANCED = _native.GpmFactor.balanced


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


@pytest.mark.parametrize("joints", [7, 4, 12])
def test_generalized_jacobian_is_eq_4_by_a_dense_solve(joints):
    rng = np.random.default_rng(joints)
    mass = _spd(rng, 6 + joints)
    frame = rng.normal(size=(6, 6 + joints))
    generalized, coupling = _native.generalized_jacobian(mass, frame)
    expected_coupling = np.linalg.solve(mass[:6, :6], mass[:6, 6:])
    assert np.allclose(coupling, expected_coupling, atol=1e-12)
    assert np.allclose(generalized, frame[:, 6:] - frame[:, :6] @ expected_coupling, atol=1e-12)
    assert generalized.flags.c_contiguous and generalized.shape == (6, joints)


def test_generalized_jacobian_refuses_what_is_not_a_free_floating_mass_matrix():
    rng = np.random.default_rng(1)
    mass = _spd(rng, 13)
    with pytest.raises(np.linalg.LinAlgError, match="positive definite"):
        _native.generalized_jacobian(-mass, rng.normal(size=(6, 13)))
    bad = mass.copy()
    bad[0, 0] = np.nan
    with pytest.raises(np.linalg.LinAlgError):
        _native.generalized_jacobian(bad, rng.normal(size=(6, 13)))
    with pytest.raises(ValueError, match="frame_jacobian"):
        _native.generalized_jacobian(mass, rng.normal(size=(6, 12)))
    with pytest.raises(ValueError, match="mass"):
        _native.generalized_jacobian(mass[:, :12], rng.normal(size=(6, 13)))
    with pytest.raises(ValueError, match="mass"):
        _native.generalized_jacobian(np.eye(5), np.zeros((6, 5)))


@pytest.mark.parametrize("shape", [(6, 7), (3, 7), (5, 9), (2, 3)])
@pytest.mark.parametrize("seed", range(5))
def test_qr_route_is_the_minimum_norm_solution_with_an_exact_kernel(shape, seed):
    """Well-conditioned wide J: the 4-tuple route. J^+ x_dot equals numpy's pinv solution, the
    kernel rows are orthonormal and annihilated by J, the singular values are numpy's."""
    rows, cols = shape
    rng = np.random.default_rng(seed)
    sigma = np.sort(rng.uniform(0.05, 5.0, rows))[::-1]
    jac = matrix_with_singular_values(rng, rows, cols, sigma)
    twist = rng.normal(size=rows)
    answer = _native.minimum_norm(jac, twist, SINGULAR_THRESHOLD, MAX_DAMPING)
    assert len(answer) == 4, "QR route expected"
    null_rows, singular_values, sigma_min, particular = answer
    assert null_rows.shape == (cols - rows, cols)
    assert np.allclose(null_rows @ null_rows.T, np.eye(cols - rows), atol=1e-13)
    assert np.abs(jac @ null_rows.T).max() < 1e-13 * sigma[0]
    assert np.allclose(particular, np.linalg.pinv(jac) @ twist, atol=1e-12 * np.linalg.norm(twist) / sigma[-1])
    assert np.allclose(singular_values, np.linalg.svd(jac, compute_uv=False), rtol=1e-10)
    assert sigma_min == singular_values[-1]


@pytest.mark.parametrize(
    "case", ["damped", "ill_conditioned", "square", "tall", "rank_deficient"],
)
def test_everything_else_takes_the_svd_route_and_matches_numpy(case):
    """Near-singular (damping needed), kappa > 1e4 (Gram eigenvalues too inaccurate), square and
    tall J: the 7-tuple SVD route, with the damping schedule of solvers.linalg."""
    rng = np.random.default_rng(7)
    rows, cols, sigma = {
        "damped": (6, 7, [3.0, 2.0, 1.5, 1.0, 0.5, 4e-3]),
        "ill_conditioned": (6, 7, [300.0, 2.0, 1.5, 1.0, 0.5, 0.02]),
        "square": (7, 7, np.linspace(3.0, 0.5, 7)),
        "tall": (7, 3, [2.0, 1.0, 0.5]),
        "rank_deficient": (6, 7, [3.0, 2.0, 1.5, 1.0, 0.5, 0.0]),
    }[case]
    jac = matrix_with_singular_values(rng, rows, cols, np.asarray(sigma))
    twist = rng.normal(size=rows)
    answer = _native.minimum_norm(jac, twist, SINGULAR_THRESHOLD, MAX_DAMPING)
    assert len(answer) == 7, "SVD route expected"
    right_t, singular_values, sigma_min, damping, inverse_sigma, left_t, particular = answer
    u, s, vt = np.linalg.svd(jac)
    rank = min(rows, cols)
    assert np.allclose(singular_values, s, atol=1e-13 * s[0])
    assert damping == pytest.approx(np.sqrt(damping_for(s[-1], SINGULAR_THRESHOLD, MAX_DAMPING)), abs=1e-15)
    assert np.allclose(right_t @ right_t.T, np.eye(cols), atol=1e-13)
    assert np.allclose(left_t @ left_t.T, np.eye(rank), atol=1e-13)
    distinct = int(np.sum(s > 1e-12 * s[0]))  # a zero singular value's vector is not unique
    assert np.allclose(np.abs(right_t[:distinct] @ vt[:distinct].T), np.eye(distinct), atol=1e-9)  # up to sign
    factors = s / (s**2 + damping**2) if damping > 0 else np.divide(1.0, s, out=np.zeros_like(s), where=s > 0)
    expected = vt[:rank].T @ (factors * (u[:, :rank].T @ twist))
    assert np.allclose(inverse_sigma, factors, rtol=1e-12)
    assert np.allclose(particular, expected, atol=1e-10 * (1 + np.linalg.norm(expected)))
    assert np.isfinite(particular).all()


def test_svd_route_without_a_twist_and_the_pseudoinverse_entry():
    rng = np.random.default_rng(3)
    jac = rng.normal(size=(6, 7))
    answer = _native.pseudoinverse(jac, None, SINGULAR_THRESHOLD, MAX_DAMPING)
    assert len(answer) == 7 and answer[6] is None
    right_t, _, _, _, inverse_sigma, left_t, _ = answer
    assert np.allclose((right_t[:6].T * inverse_sigma) @ left_t, np.linalg.pinv(jac), atol=1e-12)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_or_empty_jacobians_raise_linalg_error(bad):
    jac = np.ones((6, 7))
    jac[1, 2] = bad
    for function in (_native.minimum_norm, _native.pseudoinverse):
        with pytest.raises(np.linalg.LinAlgError, match="not finite"):
            function(jac, np.zeros(6), SINGULAR_THRESHOLD, MAX_DAMPING)
        with pytest.raises(np.linalg.LinAlgError, match="empty"):
            function(np.zeros((0, 7)), np.zeros(0), SINGULAR_THRESHOLD, MAX_DAMPING)


def test_argument_shapes_and_types_are_checked_by_name():
    jac = np.random.default_rng(0).normal(size=(6, 7))
    with pytest.raises(ValueError, match="twist"):
        _native.minimum_norm(jac, np.zeros(5), SINGULAR_THRESHOLD, MAX_DAMPING)
    with pytest.raises(ValueError, match="jacobian"):
        _native.minimum_norm(np.zeros(7), np.zeros(6), SINGULAR_THRESHOLD, MAX_DAMPING)
    with pytest.raises(ValueError, match="particular"):
        _native.gpm_step(np.zeros(7), np.zeros(6), np.zeros((1, 7)), V_S, 1e-6, -1.0, 1e-4, BALANCED)
    with pytest.raises(ValueError, match="null_rows"):
        _native.gpm_step(np.zeros(7), np.zeros(7), np.zeros((1, 6)), V_S, 1e-6, -1.0, 1e-4, BALANCED)
    with pytest.raises(ValueError, match="dq"):
        _native.diagnose(jac, np.zeros(6), np.zeros(6), V_S)
    with pytest.raises(ValueError, match="signs"):
        _native.solve_line(np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(3), (V_S, V_S, 1, 1, 0, 0, 0),
                           (-np.inf, np.inf), None)
    with pytest.raises(ValueError, match="7-tuple"):
        _native.solve_line(np.zeros(7), np.zeros(7), np.zeros(7), None, (V_S,), (-np.inf, np.inf), None)
    with pytest.raises(ValueError, match="both vectors or both None"):
        _native.line_answer(np.zeros((6, 7)), np.zeros(6), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), None,
                            np.ones(7), _native.LineStage.hard, 0.0, (V_S, V_S, 1, 1, 0, 0, 0), 1e-6, 1e-8)
    with pytest.raises(ValueError, match="upper"):
        _native.line_answer(np.zeros((6, 7)), np.zeros(6), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7),
                            np.zeros(3), np.ones(7), _native.LineStage.hard, 0.0, (V_S, V_S, 1, 1, 0, 0, 0), 1e-6, 1e-8)
    with pytest.raises(TypeError):
        _native.minimum_norm("not a matrix", np.zeros(6), SINGULAR_THRESHOLD, MAX_DAMPING)
    # lists are accepted and converted
    listed = _native.minimum_norm(jac.tolist(), [0.0] * 6, SINGULAR_THRESHOLD, MAX_DAMPING)
    assert np.allclose(listed[-1], 0.0)


def _gpm_reference(jac, twist, dq_now, factor, lam=-1.0, rho=1e-4, guard=1e-6):
    """Eqs. 8-11 with the explicit projector, straight from the paper's formulas."""
    pinv = np.linalg.pinv(jac)
    particular = pinv @ twist
    projector = np.eye(jac.shape[1]) - pinv @ jac
    gap = dq_now**2 - V_S**2
    gap = np.where(np.abs(gap) < guard * V_S**2, np.where(gap >= 0, guard * V_S**2, -guard * V_S**2), gap)
    h_value = np.sum(1.0 / gap**2)
    gradient = -4.0 * dq_now / gap**3
    projected = projector @ gradient
    if factor == "constant":
        k = lam
    elif factor == "sun":
        k = lam * np.linalg.norm(particular) / (np.linalg.norm(particular) + np.linalg.norm(projected))
    else:
        k = lam * np.linalg.norm(particular) / (np.linalg.norm(particular + projected) + rho)
    candidate = particular + k * projected
    gamma = gradient @ (candidate - dq_now)
    if gamma < 0:
        return candidate, k, lam, gamma, h_value, np.linalg.norm(projected)
    return particular, 0.0, 0.0, gamma, h_value, np.linalg.norm(projected)


@pytest.mark.parametrize("name", ["balanced", "sun", "constant"])
@pytest.mark.parametrize("seed", range(8))
def test_gpm_step_is_eqs_8_to_11_with_the_explicit_projector(name, seed):
    code = _native.GpmFactor.__members__[name]
    rng = np.random.default_rng(seed)
    jac = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * 0.01
    dq_now = rng.normal(size=7) * 3 * V_S
    dq_now[0] = V_S  # at the pole: guarded
    lam = -1e-12 if name == "constant" else -1.0  # constant k multiplies grad H (~1e10) directly
    null = _native.minimum_norm(jac, twist, SINGULAR_THRESHOLD, MAX_DAMPING)[0]
    particular = np.linalg.pinv(jac) @ twist
    got = _native.gpm_step(dq_now, particular, null, V_S, 1e-6, lam, 1e-4, code)
    expected = _gpm_reference(jac, twist, dq_now, name, lam)
    assert np.allclose(got[0], expected[0], rtol=1e-9, atol=1e-12)
    assert got[1:3] == pytest.approx(expected[1:3], rel=1e-9)
    for value, reference in zip(got[3:], expected[3:]):
        assert value == pytest.approx(reference, rel=1e-9)
    assert np.all(np.isfinite(got[0]))


def test_gpm_step_gate_closes_when_the_step_cannot_lower_h():
    """lambda > 0 ascends H: gamma >= 0, so lambda is set to 0 and theta_dot = J^+ x_dot."""
    rng = np.random.default_rng(2)
    jac = rng.normal(size=(6, 7))
    twist = rng.normal(size=6) * 0.01
    null = _native.minimum_norm(jac, twist, SINGULAR_THRESHOLD, MAX_DAMPING)[0]
    particular = np.linalg.pinv(jac) @ twist
    dq_now = particular.copy()  # grad H . (J^+ x_dot - theta_dot_now) = 0: only k decides
    dq, k_used, lam_used, gamma, _, _ = _native.gpm_step(dq_now, particular, null, V_S, 1e-6, 1.0, 1e-4, BALANCED)
    assert gamma >= 0 and k_used == 0.0 and lam_used == 0.0 and np.array_equal(dq, particular)
    dq, k_used, lam_used, gamma, _, _ = _native.gpm_step(dq_now, particular, null, V_S, 1e-6, -1.0, 1e-4, BALANCED)
    assert gamma < 0 and k_used < 0 and lam_used == -1.0


def test_diagnose_matches_numpy():
    rng = np.random.default_rng(4)
    jac, twist, dq = rng.normal(size=(6, 7)), rng.normal(size=6), rng.normal(size=7) * 1e-2
    dq[3] = -1e-4
    finite, residual, smallest, below = _native.diagnose(jac, twist, dq, V_S)
    assert finite and residual == pytest.approx(np.linalg.norm(jac @ dq - twist), rel=1e-14)
    assert smallest == np.abs(dq).min()
    assert below == tuple(int(i) for i in np.flatnonzero(np.abs(dq) < V_S))
    dq[2] = np.nan
    assert _native.diagnose(jac, twist, dq, V_S)[0] is False
    huge = _native.diagnose(jac, np.full(6, 1e308), np.zeros(7), V_S)
    assert huge[1] == np.inf and huge[2] == 0.0  # overflow reported as inf, never wrapped
