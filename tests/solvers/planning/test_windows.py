"""The batched windows of the planner are the plan lane's own bounds, element for element.

:func:`solvers.planning.windows.windows` must give exactly (bit for bit) what the scalar functions
the qp's plan lane calls give (:func:`solvers.resolvers.qp.constraints.slew_bounds`,
:func:`solvers.band.limit_box`, :func:`solvers.resolvers.qp.constraints.slew_window`), on random
states, still joints, one-sided boxes, a task change beyond the reach and windows the box cuts off.
"""

from __future__ import annotations

import numpy as np

from solvers.band import limit_box
from solvers.planning.windows import braked, windows
from solvers.resolvers.qp.constraints import null_coordinate
from solvers.resolvers.qp.constraints import slew_window


def _cases(rng, count: int = 200):
    n = 7
    normals = rng.normal(size=(count, n))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[rng.random((count, n)) < 0.05] = 0.0  # still joints
    particulars = rng.normal(scale=0.05, size=(count, n))
    commands = particulars + rng.normal(scale=rng.choice([0.001, 0.05], size=(count, 1)), size=(count, n))
    upper = rng.uniform(0.01, 0.2, size=(count, n))
    lower = -rng.uniform(0.01, 0.2, size=(count, n))
    one_sided = rng.random((count, n)) < 0.1
    lower = np.where(one_sided, 0.001, lower)  # a joint near its position limit: it may only move one way
    return normals, particulars, commands, lower, upper


def _scalar(n, p, now, lower, upper, weight, reach):
    n_list, p_list, now_list = n.tolist(), p.tolist(), now.tolist()
    box = limit_box(n_list, p_list, upper.tolist(), lower.tolist())
    zeta_now = null_coordinate(n_list, now_list, p_list)
    lo, hi = slew_window(zeta_now, n_list, p_list, now_list, reach, (weight * box[0], weight * box[1]))
    return lo, hi, zeta_now, box


def _keeps_the_slew(n, p, now, zeta, reach) -> bool:
    moving = np.abs(n) > 1e-12
    return bool(np.all(np.abs(p + zeta * n - now)[moving] <= reach * (1 + 1e-9) + 1e-15))


def test_windows_equal_the_scalar_bounds_of_the_plan_lane_bit_for_bit():
    rng = np.random.default_rng(3)
    normals, particulars, commands, lower, upper = _cases(rng)
    for weight in (1.0, 0.37, 1e-3):
        for reach in (0.005, 1e-6):
            batch = windows(normals, particulars, commands, lower, upper, weight, reach)
            for i in range(normals.shape[0]):
                n, p, now = normals[i], particulars[i], commands[i]
                lo, hi, zeta_now, box = _scalar(n, p, now, lower[i], upper[i], weight, reach)
                assert (batch.lo[i], batch.hi[i], batch.zeta_now[i]) == (lo, hi, zeta_now)
                assert (batch.box_lo[i], batch.box_hi[i]) == box
                assert batch.feasible[i] == (box[0] <= box[1])
                if batch.slewed[i] and batch.feasible[i]:  # every zeta of the window keeps the bound and the box
                    for zeta in np.linspace(lo, hi, 5):
                        assert _keeps_the_slew(n, p, now, zeta, reach)
                        assert weight * box[0] - 1e-15 <= zeta <= weight * box[1] + 1e-15
                elif batch.feasible[i] and np.isfinite(box).all():  # no zeta of the scaled box keeps it
                    grid = np.linspace(weight * box[0], weight * box[1], 201)
                    assert not any(_keeps_the_slew(n, p, now, zeta, reach / (1 + 1e-6)) for zeta in grid)
            assert batch.slewed.any() == (reach > 1e-5) and not batch.slewed.all()


def test_braking_keeps_the_window_or_its_point_nearest_zero():
    rng = np.random.default_rng(4)
    batch = windows(*_cases(rng, 200), 1.0, 0.005)
    bound = np.full(200, 0.01)
    lo, hi = braked(batch, bound, bound)
    assert np.all(lo <= hi)
    inside = (batch.lo <= 0.01) & (batch.hi >= -0.01)
    assert np.all(lo[inside] >= np.maximum(batch.lo[inside], -0.01))
    assert np.all(hi[inside] <= np.minimum(batch.hi[inside], 0.01))
    outside = ~inside
    nearest = np.clip(0.0, batch.lo, batch.hi)
    assert np.all(lo[outside] == nearest[outside]) and np.all(hi[outside] == nearest[outside])
