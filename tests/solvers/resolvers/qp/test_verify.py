"""The answer check's task residual is ||J dq - x_dot||, whatever the memory layout of J."""

import math

import numpy as np
import pytest

from solvers.resolvers.qp.verify import task_residual


@pytest.mark.parametrize("layout", ["C", "F", "rows", "columns"])
def test_task_residual_is_the_euclidean_norm_of_the_task_error(rng, layout):
    base = rng.normal(size=(6, 9))
    jacobian = {"C": base[:, :7].copy(), "F": np.asfortranarray(base[:, :7]), "rows": base[:3, :7],
                "columns": base[:, 1:8]}[layout]  # a non-contiguous view
    dq, twist = rng.normal(size=7), rng.normal(size=jacobian.shape[0])
    before = twist.copy()
    assert task_residual(jacobian, dq, twist) == pytest.approx(np.linalg.norm(jacobian @ dq - twist), rel=1e-12)
    assert task_residual(jacobian, np.linalg.lstsq(jacobian, twist, rcond=None)[0], twist) < 1e-12
    np.testing.assert_array_equal(twist, before)  # gemv's y is copied, not overwritten


def test_task_residual_is_not_finite_for_non_finite_velocities(rng):
    jacobian, twist = rng.normal(size=(6, 7)), rng.normal(size=6)
    for bad in (math.nan, math.inf, -math.inf):
        dq = rng.normal(size=7)
        dq[3] = bad
        assert not task_residual(jacobian, dq, twist) <= 1e-8
