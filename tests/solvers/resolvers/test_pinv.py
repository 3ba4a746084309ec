"""The baseline resolver (solvers/resolvers/pinv.py): theta_dot = J^+ x_dot."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from solvers.resolvers import PinvResolver, Status, make_resolver, resolve
from tests.conftest import VS, random_arm_state

SEEDS = st.integers(min_value=0, max_value=2**32 - 1)


@settings(max_examples=80, deadline=None)
@given(seed=SEEDS, speed=st.sampled_from([0.1, 1.0, 10.0, 1000.0]))
def test_pinv_tracks_the_twist_with_the_minimum_norm_solution(seed, speed):
    jac, twist, dq_now = random_arm_state(np.random.default_rng(seed), speed)
    result = resolve(make_resolver("pinv"), jac, twist, dq_now, VS)
    if result.diagnostics.damping == 0.0:
        assert result.status is Status.OK
        assert np.linalg.norm(jac @ result.dq - twist) <= 1e-8 * max(1.0, np.linalg.norm(twist))
        assert np.allclose(result.dq, np.linalg.lstsq(jac, twist, rcond=None)[0], atol=1e-10 * speed)
    # Any other solution differs by a null-space vector and is longer.
    null = np.linalg.svd(jac)[2][-1]
    other = result.dq + 0.1 * speed * VS * null
    assert np.linalg.norm(other) > np.linalg.norm(result.dq)
    assert result.resolver == "pinv" and result.details is None


def test_pinv_returns_a_copy_not_the_task_buffer():
    jac, twist, dq_now = random_arm_state(np.random.default_rng(1))
    first = resolve(PinvResolver(), jac, twist, dq_now, VS)
    first.dq[:] = 0.0
    second = resolve(PinvResolver(), jac, twist, dq_now, VS)
    assert np.linalg.norm(second.dq) > 0.0
