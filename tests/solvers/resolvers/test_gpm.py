"""The paper's GPM (solvers/resolvers/gpm.py, eqs. 8-11), checked against the equations
re-derived here with numpy (Moore-Penrose inverse, projector, finite differences of H)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.resolvers import GpmParameters, GpmResolver, Status, VelocityTask, resolve
from solvers.resolvers.gpm import performance_index
from tests.conftest import SINGULAR_Q, VS, random_arm_state, shared_paper_model

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
SPEEDS = st.sampled_from([0.3, 1.0, 3.0, 30.0, 1000.0])
FACTORS = st.sampled_from(["balanced", "sun", "constant"])


def h_of(dq, vs=VS):
    """Eq. 9, straight from the paper."""
    return float(np.sum(1.0 / (dq**2 - vs**2) ** 2))


def expected_step(jac, twist, dq_now, parameters: GpmParameters):
    """Eqs. 8-11 and the gamma gate, written out with numpy's pinv and an explicit projector."""
    jp = np.linalg.pinv(jac)
    particular = jp @ twist
    _, gradient = performance_index(dq_now, VS, parameters.pole_guard)
    projected = (np.eye(jac.shape[1]) - jp @ jac) @ gradient
    lam = parameters.lambda_
    if parameters.factor == "balanced":
        k = lam * np.linalg.norm(particular) / (np.linalg.norm(particular + projected) + parameters.rho)
    elif parameters.factor == "sun":
        k = lam * np.linalg.norm(particular) / (np.linalg.norm(particular) + np.linalg.norm(projected))
    else:
        k = lam
    candidate = particular + k * projected
    gamma = gradient @ (candidate - dq_now)
    return (candidate if gamma < 0 else particular), gamma, k, particular


def constant_lambda(speed):
    """A constant k of the same order as the balanced step: |k grad H| ~ |J^+ x_dot|.
    grad H ~ 4 / (speed v_s)^5 for |dq| ~ speed v_s >> v_s, and |J^+ x_dot| ~ speed v_s."""
    return -0.25 * (speed * VS) ** 6


@settings(max_examples=120, deadline=None)
@given(seed=SEEDS, speed=SPEEDS, factor=FACTORS, sign=st.sampled_from([-1.0, 1.0]))
def test_step_matches_equations_8_to_11_and_stays_on_the_task(seed, speed, factor, sign):
    jac, twist, dq_now = random_arm_state(np.random.default_rng(seed), speed)
    lam = sign * (constant_lambda(speed) if factor == "constant" else 1.0)
    parameters = GpmParameters(lambda_=lam, factor=factor)
    result = resolve(GpmResolver(parameters), jac, twist, dq_now, VS)
    if result.diagnostics.damping > 0.0:
        return  # near-singular draws are covered in test_base; eq. 8 here assumes the exact inverse
    dq, gamma, _, particular = expected_step(jac, twist, dq_now, parameters)
    scale = np.linalg.norm(particular) + np.linalg.norm(dq)
    assert np.linalg.norm(result.dq - dq) <= 1e-9 * scale
    assert result.details.gamma == pytest.approx(gamma, rel=1e-6, abs=1e-9 * abs(gamma) + 1e-300)
    # theta_dot - J^+ x_dot lies in ker J*, so the task is met to round-off.
    homogeneous = result.dq - particular
    roundoff = 1e-12 * np.linalg.norm(jac, 2) * np.linalg.norm(particular)
    assert np.linalg.norm(jac @ homogeneous) <= 1e-10 * np.linalg.norm(homogeneous) + roundoff
    if factor == "constant":  # k grad H is unbounded (why the paper rejects it): round-off scales with it
        assert result.diagnostics.task_residual <= 1e-8 * max(1.0, np.linalg.norm(twist)) + roundoff * np.linalg.norm(dq) / max(np.linalg.norm(particular), 1e-300)
    else:
        assert result.diagnostics.task_residual <= 1e-8 * max(1.0, np.linalg.norm(twist))
    assert result.status is Status.OK


@settings(max_examples=100, deadline=None)
@given(seed=SEEDS, speed=SPEEDS)
def test_gate_closed_returns_exactly_the_particular_solution(seed, speed):
    jac, twist, dq_now = random_arm_state(np.random.default_rng(seed), speed)
    task = VelocityTask(jac, twist, dq_now, VS)
    resolution = GpmResolver().resolve(task)
    if resolution.details.gamma >= 0.0:
        assert np.array_equal(resolution.dq, task.particular)
        assert resolution.details.lambda_ == 0.0 and resolution.details.k_m == 0.0
    else:
        assert resolution.details.lambda_ == -1.0 and resolution.details.k_m < 0.0


def test_gate_opens_and_closes_on_the_sign_of_gamma():
    """Joints crawling just above v_s (H falls as they speed up) and a state where the
    commanded step itself already lowers H, with both signs of lambda."""
    rng = np.random.default_rng(2)
    seen = set()
    for _ in range(200):
        jac, twist, dq_now = random_arm_state(rng, 3.0)
        for lam in (-1.0, 1.0):
            details = GpmResolver(GpmParameters(lambda_=lam)).resolve(VelocityTask(jac, twist, dq_now, VS)).details
            seen.add((lam, details.gamma < 0.0))
    assert seen == {(-1.0, True), (-1.0, False), (1.0, True), (1.0, False)}


def test_gradient_matches_finite_differences_of_eq_9():
    """H is a sum of one term per joint, so dH/dtheta_dot_i is the derivative of term i alone
    (differencing the whole sum would drown it in the other terms' round-off)."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        dq = rng.normal(size=7) * 3 * VS
        h_value, gradient = performance_index(dq, VS)
        assert h_value == pytest.approx(h_of(dq), rel=1e-12)
        for i in range(7):
            step = 1e-5 * min(abs(abs(dq[i]) - VS), VS)
            up, down = h_of(np.array([dq[i] + step])), h_of(np.array([dq[i] - step]))
            assert gradient[i] == pytest.approx((up - down) / (2 * step), rel=1e-6)


@settings(max_examples=80, deadline=None)
@given(seed=SEEDS, speed=SPEEDS, factor=st.sampled_from(["balanced", "sun"]))
def test_negative_lambda_descends_h_and_positive_lambda_ascends_it(seed, speed, factor):
    """The homogeneous term k (I - J^+ J) grad H changes H at first order by k |P grad H|^2:
    measured by a finite difference of eq. 9 itself along that term."""
    jac, twist, dq_now = random_arm_state(np.random.default_rng(seed), speed)
    for lam, direction in ((-1.0, -1.0), (1.0, 1.0)):
        task = VelocityTask(jac, twist, dq_now, VS)
        resolver = GpmResolver(GpmParameters(lambda_=lam, factor=factor))
        details = resolver.resolve(task).details
        _, gradient = performance_index(dq_now, VS)
        projected = task.pinv.null_projection(gradient)
        k = resolver.scale_factor(np.linalg.norm(task.particular), np.linalg.norm(projected))
        assert np.sign(k) == direction
        assert details.null_space_gradient_norm == pytest.approx(np.linalg.norm(projected), rel=1e-9)
        term = k * projected
        eps = 1e-6 * np.min(np.abs(np.abs(dq_now) - VS)) / max(np.abs(term).max(), 1e-300)
        change = (h_of(dq_now + eps * term) - h_of(dq_now - eps * term)) / (2 * eps)
        if abs(change) > 1e-9 * h_of(dq_now):
            assert np.sign(change) == direction


@pytest.mark.parametrize("factor", ["balanced", "sun", "constant"])
@pytest.mark.parametrize(
    "dq_now",
    [
        np.full(7, VS),
        np.full(7, -VS),
        np.zeros(7),
        np.array([VS, -VS, 0.0, VS * (1 + 1e-12), -VS * (1 - 1e-12), 1e-300, 2 * VS]),
    ],
    ids=["at+vs", "at-vs", "zero", "mixed"],
)
def test_pole_guard_keeps_everything_finite_at_and_around_the_pole(factor, dq_now):
    jac, twist, _ = random_arm_state(np.random.default_rng(6))
    lam = constant_lambda(1.0) * 1e-40 if factor == "constant" else -1.0
    result = resolve(GpmResolver(GpmParameters(lambda_=lam, factor=factor)), jac, twist, dq_now, VS)
    assert result.status is not Status.FAILED
    assert np.all(np.isfinite(result.dq))
    assert all(np.isfinite(getattr(result.details, key)) for key in ("k_m", "lambda_", "gamma", "H", "null_space_gradient_norm"))
    h_value, gradient = performance_index(dq_now, VS)
    assert np.isfinite(h_value) and np.all(np.isfinite(gradient))


def test_a_pole_guard_that_underflows_fails_instead_of_answering_with_an_infinite_h():
    """v_s so small that pole_guard * v_s^2 underflows to 0: at theta_dot_now = 0 (a pole of eq. 9)
    no finite H exists. The step must fail with a note: neither report ok with H = inf and
    gamma = NaN nor raise (a division by the zero guard would be a ZeroDivisionError)."""
    jac, twist, _ = random_arm_state(np.random.default_rng(7))
    result = resolve(GpmResolver(), jac, twist, np.zeros(7), 1e-170)
    assert result.status is Status.FAILED and np.array_equal(result.dq, np.zeros(7))
    assert "pole" in result.diagnostics.notes[0].message


def test_pole_guard_bounds_the_gap():
    h_value, gradient = performance_index(np.array([VS]), VS, pole_guard=1e-3)
    assert h_value == pytest.approx(1.0 / (1e-3 * VS**2) ** 2)
    assert gradient[0] == pytest.approx(-4 * VS / (1e-3 * VS**2) ** 3)


def test_balanced_factor_is_bounded_by_lambda_and_the_step_size():
    """Eq. 11: |k_m P grad H| <= |lambda| |J^+ x_dot| whatever H's size (the normalisation the
    paper argues for, and the reason this GPM chatters)."""
    rng = np.random.default_rng(8)
    for _ in range(100):
        jac, twist, dq_now = random_arm_state(rng, 2.0)
        task = VelocityTask(jac, twist, dq_now, VS)
        resolution = GpmResolver().resolve(task)
        homogeneous = np.linalg.norm(resolution.dq - task.particular)
        assert homogeneous <= np.linalg.norm(task.particular) * (1 + 1e-9)


def test_three_dimensional_task_uses_the_general_projection():
    model = shared_paper_model()
    jac = model.generalized_jacobian(model.configuration(np.full(7, 0.4)))[:3]
    rng = np.random.default_rng(10)
    twist, dq_now = rng.normal(size=3) * 5 * VS, rng.normal(size=7) * 5 * VS
    parameters = GpmParameters()
    result = resolve(GpmResolver(parameters), jac, twist, dq_now, VS)
    dq, _, _, _ = expected_step(jac, twist, dq_now, parameters)
    assert np.allclose(result.dq, dq, atol=1e-12)
    assert result.diagnostics.task_residual < 1e-12


def test_singular_jacobian_is_degraded_but_finite():
    model = shared_paper_model()
    jac = model.generalized_jacobian(model.configuration(SINGULAR_Q))
    rng = np.random.default_rng(12)
    result = resolve(GpmResolver(), jac, rng.normal(size=6), rng.normal(size=7) * VS, VS)
    assert result.status is Status.DEGRADED and np.all(np.isfinite(result.dq))
    assert result.diagnostics.damping > 0.0


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("lambda_", {"lambda_": float("nan")}),
        ("rho", {"rho": -1.0}),
        ("factor", {"factor": "liu"}),
        ("pole_guard", {"pole_guard": 0.0}),
        ("pole_guard", {"pole_guard": 1.0}),
    ],
)
def test_parameters_are_validated_by_field(field, kwargs):
    with pytest.raises(ValueError, match=field):
        GpmParameters(**kwargs)
