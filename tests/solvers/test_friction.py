"""LuGre friction (eq. 6): the exact update against a stiff reference, the Stribeck curve, paper mode."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from solvers.friction import FrictionParameterError, FrictionParameters, LuGre, friction_series

V_S = np.deg2rad(0.2)
PARAMS = FrictionParameters()


def stribeck_curve(v, p=PARAMS, v_s=V_S):
    """Written out from eq. 6 with dz/dt = 0, independently of the module."""
    return np.sign(v) * (p.coulomb + (p.stiction - p.coulomb) * np.exp(-((v / v_s) ** 2))) + p.sigma2 * v


def lugre_rhs(v_of_t, p=PARAMS, v_s=V_S):
    def rhs(t, z):
        v = v_of_t(t)
        g = (p.coulomb + (p.stiction - p.coulomb) * np.exp(-((v / v_s) ** 2))) / p.sigma0
        return v - np.abs(v) * z / g
    return rhs


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_exact_update_matches_stiff_integrator_on_velocity_profile(method):
    """A sinusoid through zero (sticking, reversal, sliding): z and T_f agree with Radau/BDF."""
    period, substeps = 0.01, 10
    t = np.arange(0.0, 2.0 + period / 2, period)
    rates = 5 * V_S * np.sin(2 * np.pi * 0.75 * t) + 0.5 * V_S * np.sin(2 * np.pi * 3.1 * t)
    dq = np.column_stack([rates, -rates])
    friction, z = friction_series(dq, period, PARAMS, V_S, substeps=substeps)

    v_of_t = lambda s: np.array([np.interp(s, t, rates), -np.interp(s, t, rates)])  # noqa: E731
    reference = solve_ivp(lugre_rhs(v_of_t), (0.0, t[-1]), np.zeros(2), method=method, t_eval=t,
                          rtol=1e-9, atol=1e-13, max_step=period / 20)
    assert reference.success
    z_ref = reference.y.T
    scale = PARAMS.stiction / PARAMS.sigma0
    assert np.max(np.abs(z - z_ref)) < 2e-3 * scale
    torque_ref = LuGre(PARAMS, V_S).torque(z_ref, dq)
    assert np.max(np.abs(friction - torque_ref)) < 2e-3 * PARAMS.stiction
    # and it converges to the reference as the sub-steps shrink (it is not just a loose bound)
    _, z_fine = friction_series(dq, period, PARAMS, V_S, substeps=100)
    assert np.max(np.abs(z_fine - z_ref)) < 2e-5 * scale
    # the profile really exercised the stick-slip regime: the bristles saturated in both directions
    assert z.max() > 0.6 * scale and z.min() < -0.6 * scale


def test_held_velocity_update_is_exact():
    """With theta_dot constant the closed-form step equals the ODE solution to integrator precision."""
    lugre = LuGre(PARAMS, V_S)
    for v in (0.3 * V_S, -2 * V_S, 10 * V_S):
        h = 3e-3
        z0 = -0.5 * PARAMS.coulomb / PARAMS.sigma0 * np.sign(v)
        ref = solve_ivp(lugre_rhs(lambda s: v), (0.0, h), [z0], method="Radau", rtol=1e-11, atol=1e-15)
        assert lugre.step(z0, v, h) == pytest.approx(ref.y[0, -1], rel=1e-6, abs=1e-13)


@pytest.mark.parametrize("ratio", [-20.0, -3.0, -1.0, -0.4, 0.1, 0.5, 1.0, 2.0, 8.0])
def test_steady_state_friction_is_the_stribeck_curve(ratio):
    """Held at theta_dot for many bristle time constants, T_f settles on the Stribeck curve."""
    v = ratio * V_S
    samples = 400
    dq = np.full((samples, 1), v)
    friction, z = friction_series(dq, 0.05, PARAMS, V_S, substeps=4)
    assert friction[-1, 0] == pytest.approx(stribeck_curve(v), rel=1e-9)
    assert LuGre(PARAMS, V_S).steady_state(v) == pytest.approx(stribeck_curve(v), rel=1e-12)


def test_stribeck_curve_shape():
    """Stiction at rest, Coulomb plus viscous far above v_s: the curve the defaults must give."""
    lugre = LuGre(PARAMS, V_S)
    assert lugre.steady_state(1e-9) == pytest.approx(1.5, rel=1e-6)
    assert lugre.steady_state(1.0) == pytest.approx(1.0 + 0.4, rel=1e-9)
    assert lugre.steady_state(-1.0) == pytest.approx(-1.4, rel=1e-9)


def test_paper_mode_is_seeded_and_reproducible_bit_for_bit(rng):
    dq = V_S * rng.normal(size=(300, 7))
    params = FrictionParameters(mode="paper")
    first = friction_series(dq, 0.1, params, V_S, substeps=20, seed=7)
    second = friction_series(dq, 0.1, params, V_S, substeps=20, seed=7)
    other = friction_series(dq, 0.1, params, V_S, substeps=20, seed=8)
    assert first[0].tobytes() == second[0].tobytes() and first[1].tobytes() == second[1].tobytes()
    assert not np.array_equal(first[0], other[0])


def test_paper_mode_draws_bristles_within_range_below_stribeck_only(rng):
    dq = V_S * rng.uniform(-3, 3, size=(500, 7))
    params = FrictionParameters(mode="paper", bristle_range=0.5)
    _, z = friction_series(dq, 0.1, params, V_S, substeps=10, seed=3)
    _, z_lugre = friction_series(dq, 0.1, FrictionParameters(), V_S, substeps=10)
    lugre = LuGre(params, V_S)
    slow = np.abs(dq) < V_S
    assert np.all(np.abs(z[slow]) <= 0.5 * lugre.bristle_limit(dq[slow]) + 1e-18)
    # the draws are spread over the range, not stuck at one value
    assert np.std(z[slow] / lugre.bristle_limit(dq[slow])) > 0.2
    # above v_s paper mode is the LuGre ODE: with no slow sample at all the two modes coincide exactly
    fast = 2 * V_S + np.abs(dq)
    assert np.array_equal(friction_series(fast, 0.1, params, V_S, substeps=10, seed=3)[1],
                          friction_series(fast, 0.1, FrictionParameters(), V_S, substeps=10)[1])
    assert not np.array_equal(z, z_lugre)


def test_no_friction_mode():
    friction, z = friction_series(np.ones((5, 2)), 0.1, FrictionParameters(mode="none"), V_S)
    assert not friction.any() and not z.any()


@pytest.mark.parametrize("field,value", [("sigma0", 0.0), ("sigma1", -1.0), ("coulomb", float("nan")),
                                         ("stiction", 0.5), ("mode", "coulomb"), ("bristle_range", 2.0),
                                         ("stribeck_velocity", -1.0)])
def test_bad_parameters_are_named(field, value):
    with pytest.raises(FrictionParameterError) as info:
        LuGre(FrictionParameters(**{field: value}), V_S)
    assert info.value.field == field and str(info.value).startswith(field)


def test_blocked_evaluation_equals_one_block(rng, monkeypatch):
    """Splitting the run into coefficient blocks (to bound memory) changes nothing, bit for bit."""
    import solvers.friction as friction

    dq = 3 * V_S * rng.normal(size=(120, 7))
    for mode in ("lugre", "paper"):
        params = FrictionParameters(mode=mode)
        whole = friction_series(dq, 0.1, params, V_S, substeps=7, seed=2)
        monkeypatch.setattr(friction, "SUBSTEP_BLOCK", 20)  # 2 periods per block, 60 blocks
        blocked = friction_series(dq, 0.1, params, V_S, substeps=7, seed=2)
        monkeypatch.undo()
        assert whole[0].tobytes() == blocked[0].tobytes() and whole[1].tobytes() == blocked[1].tobytes()


@pytest.mark.parametrize("changes", [
    {"sigma0": 1e12, "coulomb": 1e-9, "stiction": 1e-9},  # smallest g = 1e-21 rad
    {"sigma0": 1e-6, "coulomb": 1e6, "stiction": 1e6, "sigma1": 1e12, "sigma2": 1e12},  # largest g
    {"stribeck_velocity": 1e-6},
    {"stribeck_velocity": 10.0},
])
def test_extreme_accepted_parameters_give_finite_friction(changes, rng):
    """The accepted ranges are chosen so nothing under- or overflows (fuzzing found NaN torques)."""
    dq = np.concatenate([np.zeros((3, 7)), rng.normal(size=(50, 7)) * 10.0 ** rng.uniform(-9, 2, size=(50, 7))])
    for mode in ("lugre", "paper"):
        friction, z = friction_series(dq, 0.01, FrictionParameters(mode=mode, **changes), V_S, substeps=10)
        assert np.all(np.isfinite(friction)) and np.all(np.isfinite(z))
