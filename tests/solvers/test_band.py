"""Band-free feasibility against brute force: a dense grid along ker J, random J, random twists."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from solvers.band import (
    band_free,
    fewest_in_band_series,
    line_intervals,
    line_most_clear_batch,
    most_clear_joints,
)
from solvers.linalg import minimum_norm_solution

V_S = 3.5e-3


def _grid_counts(normal, particular, floor, limit, z):
    """Clear joints at each z of a dense grid (brute force, no interval logic); -1 where some
    joint is beyond the limit, when other grid points keep every joint within it."""
    speeds = np.abs(particular[None, :] + z[:, None] * normal[None, :])
    counts = ((speeds >= floor) & (speeds <= limit)).sum(axis=1)
    within = (speeds <= limit).all(axis=1)
    return np.where(within, counts, -1) if within.any() else counts


def _random_line(rng, joints=7):
    jacobian = rng.normal(size=(joints - 1, joints))
    twist = rng.normal(size=joints - 1) * rng.choice([1e-3, 1e-2, 3e-2])
    pinv, particular = minimum_norm_solution(jacobian, twist)
    return jacobian, twist, pinv.null_vector, particular


@pytest.mark.parametrize("seed", range(40))
def test_line_intervals_match_a_dense_grid(seed):
    rng = np.random.default_rng(seed)
    _, _, normal, particular = _random_line(rng)
    limit = rng.choice([0.01, 0.02, 0.05])
    band = line_intervals(normal, particular, V_S, limit)
    # every joint's clear set lies within [-R, R] (each |n_i| is well above 0 for a random J)
    reach = ((limit + np.abs(particular)) / np.abs(normal)).max() * 1.01
    z = np.linspace(-reach, reach, 1_000_001)
    counts = _grid_counts(normal, particular, V_S, limit, z)
    joints = normal.size
    inside = np.zeros(z.size, dtype=bool)
    for lo, hi in band.intervals:
        assert lo <= hi
        inside |= (z >= lo) & (z <= hi)
    step = z[1] - z[0]
    edge = np.zeros(z.size, dtype=bool)  # grid points within a step of an endpoint: rounding
    for lo, hi in band.intervals:
        edge |= (np.abs(z - lo) < step) | (np.abs(z - hi) < step)
    agree = (counts == joints) == inside
    assert np.all(agree | edge)
    # the grid's best count is the exact one, or below it only when the best set is thinner than a step
    assert counts.max() <= band.most_clear
    assert band.most_clear - counts.max() <= 1
    if counts.max() == joints:
        assert band.feasible


def test_line_intervals_feasibility_against_grid_many_states():
    """Empty vs non-empty on 300 random states: the exact answer and a fine grid agree."""
    rng = np.random.default_rng(12)
    disagreements = 0
    infeasible = 0
    for _ in range(300):
        _, _, normal, particular = _random_line(rng)
        limit = 0.01
        band = line_intervals(normal, particular, V_S, limit)
        reach = (limit + np.abs(particular).max()) / np.abs(normal).max() * 1.01
        z = np.linspace(-reach, reach, 200_001)
        grid = bool((_grid_counts(normal, particular, V_S, limit, z) == normal.size).any())
        infeasible += not band.feasible
        if grid != band.feasible:
            # only allowed when the feasible set is narrower than the grid step
            widths = [hi - lo for lo, hi in band.intervals]
            assert band.feasible and max(widths) < 2 * (z[1] - z[0])
            disagreements += 1
    assert 0 < infeasible < 300  # both outcomes occur, so the test can fail either way
    assert disagreements <= 3


def test_unbounded_line_is_feasible_when_every_joint_moves():
    rng = np.random.default_rng(3)
    _, _, normal, particular = _random_line(rng)
    band = line_intervals(normal, particular, V_S, None)
    assert band.feasible and band.intervals[0][0] == -math.inf and band.intervals[-1][1] == math.inf


def test_still_joint_in_the_band_makes_every_state_infeasible():
    normal = np.array([0.0, 0.6, 0.8])
    particular = np.array([1e-3, 0.0, 0.0])  # joint 0 cannot move and sits in the band
    band = line_intervals(normal, particular, V_S, 1.0)
    assert not band.feasible and band.fewest_in_band == 1
    particular[0] = 0.5  # clear: now joints 1 and 2 decide
    assert line_intervals(normal, particular, V_S, 1.0).feasible


def _random_lines(seed, count):
    """``count`` random states stacked: J (N, 6, 7), x_dot, n, p."""
    rng = np.random.default_rng(seed)
    return [np.array(column) for column in zip(*(_random_line(rng) for _ in range(count)))]


def test_batch_equals_the_sweep():
    _, _, normals, particulars = _random_lines(5, 200)
    for limit in (0.01, 0.05, None):
        batch = line_most_clear_batch(normals, particulars, V_S, limit)
        exact = [line_intervals(n, p, V_S, limit).most_clear for n, p in zip(normals, particulars)]
        assert batch.tolist() == exact


def _brute_most_clear(basis, particular, floor, limit, samples=200_000, seed=0):
    """Brute force over random z in the box the limits allow (k > 1): a lower bound on the best count."""
    rng = np.random.default_rng(seed)
    k = basis.shape[1]
    reach = (limit + np.abs(particular).max()) * 1.01
    z = rng.uniform(-reach, reach, size=(samples, k))
    speeds = np.abs(particular[None, :] + z @ basis.T)
    return int(((speeds >= floor) & (speeds <= limit)).sum(axis=1).max())


@pytest.mark.parametrize("seed", range(4))
def test_milp_for_a_larger_null_space_against_sign_enumeration(seed):
    """k = 3 (2 task rows, 5 joints): the MILP's count equals an exhaustive search over subsets
    and sides (one LP each), and random sampling never beats it."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(100 + seed)
    joints = 5
    jacobian = rng.normal(size=(2, joints))
    twist = rng.normal(size=2) * 0.02
    pinv, particular = minimum_norm_solution(jacobian, twist)
    basis = pinv.null_basis
    limit = 0.006
    best = most_clear_joints(basis, particular, V_S, limit)

    def feasible(subset, sides):  # V_S <= sigma_i (p_i + N_i z) <= limit for i in subset
        rows, rhs = [], []
        for i, s in zip(subset, sides):
            rows.append(-s * basis[i]); rhs.append(s * particular[i] - V_S)
            rows.append(s * basis[i]); rhs.append(limit - s * particular[i])
        result = linprog(np.zeros(basis.shape[1]), A_ub=np.array(rows), b_ub=np.array(rhs),
                         bounds=[(None, None)] * basis.shape[1], method="highs")
        return result.status == 0

    exhaustive = 0
    for size in range(joints, 0, -1):
        if any(feasible(subset, sides) for subset in itertools.combinations(range(joints), size)
               for sides in itertools.product((1, -1), repeat=size)):
            exhaustive = size
            break
    assert best == exhaustive
    assert _brute_most_clear(basis, particular, V_S, limit) <= best


def test_band_free_on_a_square_jacobian():
    jacobian = np.eye(3)
    assert band_free(jacobian, [0.01, -0.02, 0.03], V_S, 0.1).feasible
    check = band_free(jacobian, [0.01, 1e-3, 0.03], V_S, 0.1)
    assert not check.feasible and check.fewest_in_band == 1


def test_series_uses_the_witness_and_agrees_with_band_free():
    jacobians, twists, _, particular = _random_lines(8, 60)
    series = fewest_in_band_series(jacobians, twists, particular, V_S, 0.01)
    exact = [band_free(j, t, V_S, 0.01).fewest_in_band for j, t in zip(jacobians, twists)]
    assert series.tolist() == exact
    assert any(exact) and not all(exact)


def test_slew_limited_floor_between_the_free_and_the_frozen_null_space():
    """Reach 0 keeps z at its start (pinv's count); more reach never costs more; unbounded reach is
    never below the states' own floors (sum of fewest_in_band), a bound no path can beat."""
    from solvers.band import slew_limited_floor

    rng = np.random.default_rng(5)
    normals, particulars = [], []
    _, _, normal, particular = _random_line(rng)
    for _ in range(30):  # a slowly drifting task: a path of states
        normal = normal + rng.normal(size=7) * 0.02
        normal /= np.linalg.norm(normal)
        particular = particular + rng.normal(size=7) * 2e-3
        normals.append(normal.copy())
        particulars.append(particular.copy())
    lower, upper = np.full((30, 7), -0.2), np.full((30, 7), 0.2)
    counted = np.ones(30, dtype=bool)
    frozen = slew_limited_floor(normals, particulars, lower, upper, V_S, np.zeros(30), counted)
    pinv_count = int((np.abs(np.array(particulars)) < V_S).sum())
    assert frozen == pinv_count
    costs = [slew_limited_floor(normals, particulars, lower, upper, V_S, np.full(30, r), counted)
             for r in (1e-3, 1e-2, 1.0)]
    assert frozen >= costs[0] >= costs[1] >= costs[2]
    floors = sum(line_intervals(n, p, V_S, 0.2).fewest_in_band for n, p in zip(normals, particulars))
    assert costs[2] >= floors
