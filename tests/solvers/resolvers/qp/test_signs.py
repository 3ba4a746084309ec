import numpy as np
import pytest

from solvers.resolvers.qp import SIGN_POLICIES, choose_signs

V_S = 3.5e-3


def test_keep_uses_the_current_side_when_clear_of_the_band_else_the_reference():
    dq_now = np.array([2 * V_S, -2 * V_S, 0.5 * V_S, -0.5 * V_S, V_S, 0.0])
    reference = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 0.0])
    assert choose_signs("keep", dq_now, reference, V_S).tolist() == [1, -1, -1, 1, 1, 1]


def test_every_policy_starts_from_keeps_signs_and_an_unknown_one_is_refused():
    dq_now = np.array([2 * V_S, -0.1 * V_S, 0.0, 0.0])
    reference = np.array([-1.0, 1.0, -1.0, 1e-12])
    for policy in SIGN_POLICIES:
        assert choose_signs(policy, dq_now, reference, V_S).tolist() == [1, 1, -1, 1]
    with pytest.raises(ValueError, match="sign_policy"):
        choose_signs("reference", dq_now, reference, V_S)


def test_signs_are_always_plus_or_minus_one():
    rng = np.random.default_rng(3)
    for policy in SIGN_POLICIES:
        for _ in range(20):
            dq_now = rng.normal(size=7) * V_S * rng.choice([0.0, 1e-9, 1.0, 10.0])
            reference = rng.normal(size=7) * V_S * rng.choice([0.0, 1.0])
            signs = choose_signs(policy, dq_now, reference, V_S)
            assert set(np.abs(signs).tolist()) == {1.0}


def test_unknown_policy_raises():
    with pytest.raises(ValueError, match="sign_policy"):
        choose_signs("coin", np.zeros(2), np.zeros(2), V_S)
