"""The resolver front (solvers/resolvers/base.py): honest statuses, common diagnostics, and
finite output whatever the input."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg.blas import dnrm2  # overflow-free norm for the 1e300 cases

from solvers.resolvers import (
    Diagnostics,
    GpmParameters,
    Resolution,
    ResolveResult,
    Status,
    UnknownResolverError,
    VelocityTask,
    make_resolver,
    resolve,
)
from solvers.resolvers.base import FLOOR_TOLERANCE
from tests.conftest import SINGULAR_Q, VS, random_arm_state, shared_paper_model

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)
RESOLVERS = ("pinv", "gpm", "gpm-sun", "gpm-constant")


def resolver_named(name):
    if name == "gpm-sun":
        return make_resolver("gpm", GpmParameters(factor="sun"))
    if name == "gpm-constant":
        return make_resolver("gpm", GpmParameters(factor="constant", lambda_=-1e-20))
    return make_resolver(name)


class Raising:
    name = "raising"

    def __init__(self, error):
        self.error = error

    def resolve(self, task):
        raise self.error


class Returning:
    name = "returning"

    def __init__(self, dq, status=Status.OK):
        self.dq, self.status = dq, status

    def resolve(self, task):
        return Resolution(dq=self.dq, status=self.status)


def check_common_diagnostics(result, jac, twist, vs):
    """Every field of Diagnostics recomputed from its definition."""
    d = result.diagnostics
    assert np.all(np.isfinite(result.dq))
    assert np.isfinite(d.task_residual) and np.isfinite(d.sigma_min) and np.isfinite(d.solve_time_us)
    with np.errstate(over="ignore", invalid="ignore"):
        error = jac @ result.dq - twist
        largest = np.abs(error).max()
        residual = largest * np.linalg.norm(error / largest) if largest > 0 else 0.0  # no underflow
    if np.isfinite(residual):  # equal up to the round-off of forming J dq - x_dot
        roundoff = 1e-14 * (np.linalg.norm(jac, 2) * dnrm2(result.dq) + dnrm2(twist))
        assert d.task_residual == pytest.approx(residual, rel=1e-9, abs=roundoff + 1e-290)  # 1e-290: denormal round-off
    assert d.min_abs_dq == np.abs(result.dq).min()
    below = tuple(np.flatnonzero(np.abs(result.dq) < vs * (1 - FLOOR_TOLERANCE)))
    assert d.joints_below_stribeck == below
    if result.status is Status.OK:
        assert d.notes == () and d.damping == 0.0


@settings(max_examples=150, deadline=None)
@given(
    seed=SEEDS,
    name=st.sampled_from(RESOLVERS),
    twist_scale=st.sampled_from([0.0, 1e-300, 1e-12, 1e-3, 1.0, 1e6, 1e150, 1e300]),
    near_singular=st.booleans(),
)
def test_output_is_finite_and_status_honest_on_any_state(seed, name, twist_scale, near_singular):
    rng = np.random.default_rng(seed)
    model = shared_paper_model()
    quat = rng.normal(size=4) * rng.choice([1e-150, 1.0, 1e150])  # extreme scales, any attitude
    q = SINGULAR_Q + rng.normal(size=7) * rng.choice([0.0, 1e-9, 1e-4]) if near_singular else rng.uniform(-np.pi, np.pi, 7)
    jac = model.generalized_jacobian(model.configuration(q, rng.normal(size=3) * 1e3, quat))
    twist = rng.normal(size=6) * twist_scale
    dq_now = rng.normal(size=7) * VS * rng.choice([0.0, 0.5, 1.0, 3.0, 1e3])
    result = resolve(resolver_named(name), jac, twist, dq_now, VS)
    check_common_diagnostics(result, jac, twist, VS)
    damped = np.linalg.svd(jac, compute_uv=False)[-1] < 1e-2
    if result.status is Status.FAILED:
        assert np.array_equal(result.dq, np.zeros(7)) and result.diagnostics.notes
    elif damped:
        assert result.status is Status.DEGRADED and result.diagnostics.damping > 0.0
        assert "near_singular" in [note.code for note in result.diagnostics.notes]
    else:
        assert result.status is Status.OK
    if twist_scale <= 1e6 and not damped:
        # Feasible and representable: the task is met and nothing fails.
        assert result.status is Status.OK
        assert result.diagnostics.task_residual <= 1e-8 * max(1.0, np.linalg.norm(twist))


def test_overflowing_twist_fails_safely_with_zero_command():
    jac, _, dq_now = random_arm_state(np.random.default_rng(3))
    result = resolve(make_resolver("pinv"), jac, np.full(6, 1e308), dq_now, VS)
    assert result.status is Status.FAILED and np.array_equal(result.dq, np.zeros(7))
    assert result.diagnostics.task_residual == np.finfo(float).max
    # J^+ x_dot itself overflows (QR route) or only the residual does: either note says so
    assert result.diagnostics.notes[-1].code in ("residual_overflow", "non_finite")


def test_huge_representable_twist_is_solved_exactly():
    """1e300 is absurd but representable: BLAS norms scale, so nothing overflows."""
    jac, _, dq_now = random_arm_state(np.random.default_rng(3))
    twist = np.full(6, 1e300)
    result = resolve(make_resolver("gpm"), jac, twist, dq_now, VS)
    assert result.status is Status.OK
    assert result.diagnostics.task_residual <= 1e-12 * np.linalg.norm(twist / 1e300) * 1e300


@pytest.mark.parametrize("error", [np.linalg.LinAlgError("boom"), ValueError("bad"), FloatingPointError("fp")])
def test_resolver_exception_becomes_failed_status(error):
    jac, twist, dq_now = random_arm_state(np.random.default_rng(4))
    result = resolve(Raising(error), jac, twist, dq_now, VS)
    assert result.status is Status.FAILED
    assert np.array_equal(result.dq, np.zeros(7))
    assert [(n.code, n.message) for n in result.diagnostics.notes] == [("resolver_error", f"resolver error: {error}")]
    assert result.diagnostics.task_residual == pytest.approx(np.linalg.norm(twist))
    assert result.diagnostics.joints_below_stribeck == tuple(range(7))


@pytest.mark.parametrize(
    ("dq", "note"),
    [
        (np.array([1.0, np.nan, 0, 0, 0, 0, 0]), "non-finite"),
        (np.array([np.inf, 0, 0, 0, 0, 0, 0]), "non-finite"),
        (np.zeros(6), "(6,) joint velocities for 7 joints"),
    ],
)
def test_bad_resolver_output_becomes_failed_status(dq, note):
    jac, twist, dq_now = random_arm_state(np.random.default_rng(5))
    result = resolve(Returning(dq), jac, twist, dq_now, VS)
    assert result.status is Status.FAILED and np.array_equal(result.dq, np.zeros(7))
    assert note in result.diagnostics.notes[-1].message


def test_huge_but_finite_output_is_not_mistaken_for_non_finite():
    """Entries whose sum overflows are still finite: the exact elementwise check decides; the
    answer is then withheld only because its residual overflows."""
    jac, twist, dq_now = random_arm_state(np.random.default_rng(5))
    result = resolve(Returning(np.full(7, 1e308)), jac, twist, dq_now, VS)
    assert result.status is Status.FAILED
    # J^+ x_dot itself overflows (QR route) or only the residual does: either note says so
    assert result.diagnostics.notes[-1].code in ("residual_overflow", "non_finite")
    assert "non_finite" not in [note.code for note in result.diagnostics.notes]


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((np.ones((6, 7)), np.ones(5), np.zeros(7), VS), "twist"),
        ((np.ones((6, 7)), np.ones(6), np.zeros(3), VS), "dq_now"),
        ((np.ones(6), np.ones(6), np.zeros(7), VS), "jacobian"),
        ((np.ones((6, 7)), np.ones(6), np.zeros(7), 0.0), "stribeck_velocity"),
        ((np.ones((6, 7)), np.ones(6), np.zeros(7), float("nan")), "stribeck_velocity"),
    ],
)
def test_malformed_task_is_rejected_naming_the_field(args, field):
    with pytest.raises(ValueError, match=field):
        VelocityTask(*args)
    result = resolve(make_resolver("gpm"), *args)
    assert result.status is Status.FAILED and field in result.diagnostics.notes[0].message
    assert np.all(result.dq == 0.0)


def test_non_finite_jacobian_fails_with_a_note():
    jac, twist, dq_now = random_arm_state(np.random.default_rng(6))
    jac[1, 2] = np.nan
    result = resolve(make_resolver("gpm"), jac, twist, dq_now, VS)
    assert result.status is Status.FAILED and np.all(result.dq == 0.0)
    assert "SVD" in result.diagnostics.notes[0].message


def test_degraded_status_keeps_the_resolver_notes():
    model = shared_paper_model()
    jac = model.generalized_jacobian(model.configuration(SINGULAR_Q))
    result = resolve(Returning(np.ones(7), Status.OK), jac, np.zeros(6), np.zeros(7), VS)
    assert result.status is Status.DEGRADED
    assert result.diagnostics.damping > 0.0 and result.diagnostics.sigma_min < 1e-6


def test_optimise_false_is_the_baseline():
    jac, twist, dq_now = random_arm_state(np.random.default_rng(7), 2.0)
    gpm = resolve(make_resolver("gpm"), jac, twist, dq_now, VS, optimise=False)
    pinv = resolve(make_resolver("pinv"), jac, twist, dq_now, VS)
    assert gpm.resolver == "pinv" and np.array_equal(gpm.dq, pinv.dq) and gpm.details is None


def test_joints_at_the_floor_are_not_counted_as_crawling():
    jac, twist, dq_now = random_arm_state(np.random.default_rng(8))
    on_floor = np.array([VS, -VS, VS * (1 - 0.5 * FLOOR_TOLERANCE), -VS * (1 - 2 * FLOOR_TOLERANCE), -0.0, 1.0, -1.0])
    result = resolve(Returning(on_floor), jac, twist, dq_now, VS)
    assert result.diagnostics.joints_below_stribeck == (3, 4)
    assert result.diagnostics.min_abs_dq == 0.0 and np.copysign(1.0, result.diagnostics.min_abs_dq) == 1.0


def test_results_are_ordinary_frozen_dataclasses():
    jac, twist, dq_now = random_arm_state(np.random.default_rng(9))
    result = resolve(make_resolver("gpm"), jac, twist, dq_now, VS)
    assert isinstance(result, ResolveResult) and isinstance(result.diagnostics, Diagnostics)
    rebuilt = Diagnostics(**dataclasses.asdict(result.diagnostics))
    assert rebuilt == result.diagnostics
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.diagnostics.task_residual = 0.0


def test_unknown_resolver_names_the_choices():
    with pytest.raises(UnknownResolverError, match="pinv, gpm, qp"):
        make_resolver("newton")
