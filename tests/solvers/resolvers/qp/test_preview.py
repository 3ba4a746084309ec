"""The ``preview`` sign policy: its dynamic programme against brute force, its extrapolation
against exactly linear tasks, one-step callers answered exactly as by ``interval``, and whole
previewed runs verified, continuous and below the interval policy's share in the band."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from solvers.resolvers import ParameterError, Status, make_resolver, resolve
from solvers.parameters.fields import build
from solvers.resolvers.qp import PreviewSettings, QpParameters, QpResolver
from solvers.resolvers.qp.preview import (
    GRID_CELLS_PER_REACH,
    MAX_GRID_CELLS,
    PathPreview,
    plan_null_path,
    stage_costs,
)

from .cases import speed_box

V_S = 3.5e-3


def _brute_force(window, target, normals, particulars, lowers, uppers, floor, reaches):
    """The least total cost over every path on the plan's own grid (its spacing and extent), z_0
    among the same candidates: every combination enumerated, no dynamic programming."""
    lo, hi = window
    candidates = np.unique(np.clip(np.append(np.linspace(lo, hi, 2 * GRID_CELLS_PER_REACH + 1), target), lo, hi))
    total = reaches.sum()
    spacing = max(reaches.min() / GRID_CELLS_PER_REACH, (hi - lo + 2.0 * total) / MAX_GRID_CELLS, 1e-15)
    cells = int(math.ceil((hi - lo + 2.0 * total) / spacing)) + 1
    grid = lo - total + spacing * np.arange(cells)
    costs = [stage_costs(grid, normals[j], particulars[j], lowers[j], uppers[j], V_S, floor) for j in range(len(normals))]
    first = stage_costs(candidates, normals[0], particulars[0], lowers[0], uppers[0], V_S, floor)
    widths = [int(r / spacing) for r in reaches]
    best = math.inf
    for c, z0 in enumerate(candidates):
        start = int(round((z0 - grid[0]) / spacing))
        for path in itertools.product(range(cells), repeat=len(reaches)):
            previous, ok = start, True
            for index, width in zip(path, widths):
                if abs(index - previous) > width:
                    ok = False
                    break
                previous = index
            if ok:
                best = min(best, first[c] + sum(costs[j + 1][i] for j, i in enumerate(path)))
    return best


def _tasks(rng, steps, joints=4):
    normals = rng.normal(size=(steps + 1, joints))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[1:] = np.sign(np.einsum("ij,j->i", normals[1:], normals[0]))[:, None] * normals[1:]
    particulars = rng.normal(size=(steps + 1, joints)) * 3 * V_S
    lowers = np.full((steps + 1, joints), -0.05)
    uppers = np.full((steps + 1, joints), 0.05)
    return normals, particulars, lowers, uppers


@pytest.mark.parametrize("seed", range(6))
def test_plan_cost_is_the_least_over_every_path(seed):
    """The backward recursion with sliding minima finds the least total cost over all paths with
    |z_j - z_(j-1)| within reach (exhaustive enumeration on the same grid, 2 predicted steps)."""
    rng = np.random.default_rng(seed)
    normals, particulars, lowers, uppers = _tasks(rng, 2, joints=3)
    reaches = np.array([1.0, 1.0]) * V_S
    window = (-0.5 * V_S, 0.5 * V_S)
    plan = plan_null_path(window, 0.0, normals, particulars, lowers, uppers, V_S, 1.5 * V_S, reaches)
    assert plan.cost == pytest.approx(_brute_force(window, 0.0, normals, particulars, lowers, uppers, 1.5 * V_S,
                                                   reaches), abs=1e-9)
    assert window[0] <= plan.z <= window[1]
    assert np.allclose(plan.now, particulars[0] + plan.z * normals[0])


@pytest.mark.parametrize("seed", range(40))
def test_the_compiled_plan_is_the_reference(seed):
    """_native.plan_null_path (what PathPreview calls) against the numpy reference: random tasks
    with 0 to 30 predicted steps, windows from a point to wide ones, bounds tight enough to cut
    the grid, reaches of different sizes."""
    from solvers import _native

    rng = np.random.default_rng(100 + seed)
    steps = int(rng.integers(0, 31))
    normals, particulars, lowers, uppers = _tasks(rng, steps, joints=int(rng.integers(2, 8)))
    lowers *= rng.uniform(0.2, 1.0)
    uppers *= rng.uniform(0.2, 1.0)
    reaches = rng.uniform(0.2, 2.0, size=steps) * V_S
    lo = rng.normal() * 3 * V_S
    window = (lo, lo + abs(rng.normal()) * V_S * rng.choice([0.0, 1.0]))
    target = rng.normal() * 3 * V_S
    reference = plan_null_path(window, target, normals, particulars, lowers, uppers, V_S, 1.5 * V_S, reaches)
    z, now, following, cost = _native.plan_null_path(window, target, normals, particulars, lowers, uppers, V_S,
                                                     1.5 * V_S, reaches)
    assert z == pytest.approx(reference.z, abs=1e-15)
    assert cost == pytest.approx(reference.cost, rel=1e-12, abs=1e-15)
    assert np.allclose(now, reference.now, rtol=0, atol=1e-15)
    assert np.allclose(following, reference.next, rtol=1e-12, atol=1e-12)


def test_the_plan_grid_stays_bounded_for_a_tiny_step():
    """A preview_step far below the slew window's width (a client may send 1e-9 s) would ask for
    a grid of billions of cells: it is coarsened to MAX_GRID_CELLS, and the plan still answers
    within the window, at once, in both implementations."""
    from solvers import _native

    rng = np.random.default_rng(9)
    normals, particulars, lowers, uppers = _tasks(rng, 100, joints=7)
    reaches = np.full(100, 1e-13)
    window = (-0.05, 0.05)
    for plan in (plan_null_path(window, 0.0, normals, particulars, lowers, uppers, V_S, 1.5 * V_S, reaches),
                 _native.plan_null_path(window, 0.0, normals, particulars, lowers, uppers, V_S, 1.5 * V_S, reaches)):
        z = plan.z if hasattr(plan, "z") else plan[0]
        assert window[0] <= z <= window[1]


def test_the_band_count_decides_before_margin_and_speed():
    """At the largest horizon the parameters allow (100 steps), the margin and speed terms of a
    whole plan add up to less than one joint-sample in the band: a plan never buys margin or low
    speed with a joint in the band."""
    joints, steps = 7, 100
    worst_margin_and_speed = (steps + 1) * joints * 2e-4  # each term <= 1e-4 per joint and step
    assert worst_margin_and_speed < 1.0
    speeds = np.zeros((1, joints))  # every joint at rest: in the band, the margin term at its largest
    cost = stage_costs(np.zeros(1), np.zeros(joints), speeds[0], np.full(joints, -0.1), np.full(joints, 0.1), V_S,
                       1.5 * V_S)
    assert cost[0] == pytest.approx(joints + 1e-4 * joints)


def test_extrapolation_is_exact_for_linear_tasks():
    """p changing linearly in time and a fixed n (given with alternating signs, as an SVD may)
    are predicted exactly `step`, 2 `step`, ... ahead, with n's sign aligned."""
    preview = PathPreview(horizon=0.5, step=0.1)
    normal = np.array([0.6, 0.0, 0.8])
    rate = np.array([1e-3, -2e-3, 0.5e-3])
    p0 = np.array([4e-3, 1e-3, -3e-3])
    h = 0.02
    for k in range(12):
        preview.observe(normal * (-1) ** k, p0 + rate * k * h, h)
    assert preview.sign == -1.0  # the last call (k = 11) had -n
    normals, particulars, lowers, uppers = preview.predicted(np.full(3, -0.1), np.full(3, 0.1))
    now = p0 + rate * 11 * h
    expected = now[None, :] + rate[None, :] * 0.1 * np.arange(6)[:, None]
    assert np.allclose(particulars, expected, atol=1e-15)
    assert np.allclose(normals, normal)  # aligned with the first call's n
    assert normals.shape == (6, 3) and np.all(lowers == -0.1) and np.all(uppers == 0.1)


def _line_task(normal, particular):
    """A 2-D task on 3 joints whose kernel is ``normal`` and whose J^+ x_dot is ``particular``."""
    normal = normal / np.linalg.norm(normal)
    basis = np.linalg.svd(normal[None, :])[2][1:]  # two orthonormal rows perpendicular to n
    return basis, basis @ particular


def _closing_sequence(steps, h):
    """A 2-D task on 3 joints whose J^+ x_dot changes linearly in time (joint 2's part falls).
    Each step: (J, twist)."""
    normal = np.array([1.0, 0.3, -1.0]) / np.linalg.norm([1.0, 0.3, -1.0])
    sequence = []
    for k in range(steps):
        t = k * h
        particular = np.array([0.0, 6 * V_S, 0.0]) + np.array([0.0, 0.0, -4 * V_S]) * t
        particular -= (particular @ normal) * normal  # J^+ x_dot is perpendicular to ker J
        sequence.append(_line_task(normal, particular))
    return sequence


def _run(policy, sequence, h, preview=True):
    parameters = QpParameters(sign_policy=policy, margin=0.1, max_acceleration=0.02)
    resolver = QpResolver(parameters)
    state = resolver.path_preview() if preview else None
    dq = np.zeros(3)
    answers = []
    for jacobian, twist in sequence:
        result = resolve(resolver, jacobian, twist, dq, V_S, period=h, bounds=speed_box(3, 0.03), preview=state)
        assert result.status is not Status.FAILED
        assert np.linalg.norm(jacobian @ result.dq - twist) <= 1e-10
        dq = result.dq
        answers.append(dq)
    return np.array(answers)


def test_without_a_preview_the_answers_are_the_interval_policys():
    """A one-step caller (no PathPreview: every /v1/resolve request) gets exactly the interval
    policy's answer, bit for bit, along a whole sequence."""
    h = 0.1
    sequence = _closing_sequence(30, h)
    assert np.array_equal(_run("interval", sequence, h), _run("preview", sequence, h, preview=False))


def test_only_the_preview_policy_makes_a_preview():
    assert QpResolver(QpParameters()).path_preview() is None
    state = QpResolver(QpParameters(sign_policy="preview", preview=PreviewSettings(horizon=2.0, step=0.25))).path_preview()
    assert isinstance(state, PathPreview) and state.steps == 8
    assert QpResolver(QpParameters(sign_policy="preview")).path_preview() is not state  # fresh per run


@pytest.mark.parametrize("changes, field", [
    ({"horizon": 0.05, "step": 0.1}, "preview.horizon"),
    ({"horizon": 20.0, "step": 0.1}, "preview.horizon"),
    ({"step": 0.0}, "preview.step"),
    ({"step": 0.005, "horizon": 0.1}, "preview.step"),
    ({"horizon": math.inf}, "preview.horizon"),
])
def test_preview_parameters_are_checked(changes, field):
    with pytest.raises(ParameterError) as error:
        build(QpParameters, {"sign_policy": "preview", "preview": changes})
    assert error.value.field == field


def test_a_previewed_paper_run_is_verified_continuous_and_below_the_interval_policy(paper_model):
    """The paper scenario at 0.1 s with the preview policy: every command meets the task to
    1e-8 (ok or degraded alike: J* is never damped on this path), no velocity jump, every command
    within the joint limits, and fewer samples below v_s than the interval policy's run."""
    from solvers.simulation import Scenario, simulate

    scenario = Scenario(control_period=0.1)
    interval = simulate(paper_model, scenario, make_resolver("qp", QpParameters()))
    preview = simulate(paper_model, scenario, make_resolver("qp", QpParameters(sign_policy="preview")))
    s = preview.summary
    assert s["max_task_residual"] <= 1e-8
    assert s["velocity_jumps"] == 0
    assert set(preview.series["status"].tolist()) <= {"ok", "degraded"}
    limit = paper_model.limits.velocity
    assert np.all(np.abs(preview.series["dq_cmd"]) <= np.asarray(limit) * (1 + 1e-9))
    assert s["low_speed_fraction"] < interval.summary["low_speed_fraction"]


def test_preview_on_another_manoeuvre_halves_the_share_in_the_band(paper_model):
    """A seeded reachable goal other than the paper's (bench/band_goals.py's goal 1): the interval
    policy leaves 10.4 % of (joint, sample) pairs below v_s there, the preview policy 4.0 %
    (measured); asserted: less than 0.6 times, with no velocity jump and the goal reached."""
    from bench.band_goals import goal_pose
    from solvers.simulation import Scenario, simulate

    base = Scenario(control_period=0.1)
    offset = np.random.default_rng(1).uniform(-0.5, 0.5, paper_model.dof)
    scenario = base.with_changes(target_pose=goal_pose(paper_model, base, offset))
    interval = simulate(paper_model, scenario, make_resolver("qp", QpParameters())).summary
    preview = simulate(paper_model, scenario, make_resolver("qp", QpParameters(sign_policy="preview"))).summary
    assert preview["low_speed_fraction"] < 0.6 * interval["low_speed_fraction"]
    assert preview["velocity_jumps"] == 0
    assert preview["final_position_error"] < 1e-3
