"""Sweep plans: every run rebuilt from its index alone, the product layout, reachable goals, friction draws."""

import pickle

import numpy as np
import pytest

from solvers.friction import FrictionParameterError
from solvers.simulation import Scenario
from solvers.sweep import FrictionRange, PlanWorker, RandomDraws, SweepPlan, Variant

#: Summary entries that measure the machine, not the motion.
TIMINGS = ("wall_time_s", "solve_time_us")


def motion(summary):
    return {k: v for k, v in summary.items() if k not in TIMINGS}


def short_plan(paper_model, count=3, seed=7, grid=(0.0035, 0.007), friction=(), goal_offset=0.2):
    base = Scenario(duration=2.0, control_period=0.1, window=(0.2, 1.8))
    return SweepPlan(
        paper_model.robot,
        grid=tuple(base.with_changes(stribeck_velocity=v) for v in grid),
        grid_values=tuple({"stribeck_velocity": v} for v in grid),
        variants=(Variant("pinv", "pinv"), Variant("qp", "qp")),
        random=RandomDraws(count, seed, goal_offset, tuple(friction)),
    )


def test_index_layout_is_grid_then_draw_then_variant(paper_model):
    plan = short_plan(paper_model)
    assert plan.runs_total == 2 * 3 * 2 and plan.scenarios_total == 6
    runs = [plan.run(i, paper_model) for i in range(plan.runs_total)]
    assert [r.variant.label for r in runs] == ["pinv", "qp"] * 6
    assert [r.scenario_index for r in runs] == [i // 2 for i in range(12)]
    assert [(r.grid_index, r.draw) for r in runs[::2]] == [(g, d) for g in range(2) for d in range(3)]
    # Paired: both variants of a scenario index run the very same scenario.
    for a, b in zip(runs[::2], runs[1::2]):
        assert a.scenario == b.scenario
    assert runs[0].scenario.stribeck_velocity == 0.0035 and runs[-1].scenario.stribeck_velocity == 0.007
    with pytest.raises(IndexError):
        plan.run(plan.runs_total, paper_model)


def test_a_draw_depends_on_seed_and_draw_only(paper_model):
    small, large = short_plan(paper_model, count=3), short_plan(paper_model, count=10)
    # Draw d of grid point 0 is scenario d in both plans, whatever the count.
    for d in range(3):
        assert small.run(2 * d, paper_model).scenario == large.run(2 * d, paper_model).scenario
    # The same draw on the other grid point has the same goal (common random numbers across the grid).
    assert small.run(0, paper_model).scenario.target_pose == small.run(6, paper_model).scenario.target_pose
    other_seed = short_plan(paper_model, seed=8)
    assert other_seed.run(0, paper_model).scenario.target_pose != small.run(0, paper_model).scenario.target_pose
    offsets = np.array([small.run(2 * d, paper_model).varied["goal_joint_offset"] for d in range(3)])
    assert np.all(np.abs(offsets) <= 0.2) and len(np.unique(offsets)) == offsets.size


def test_random_goal_is_the_pose_at_the_offset_joints_and_is_reached(paper_model):
    plan = short_plan(paper_model, count=2)
    run = plan.run(0, paper_model)  # pinv
    q = np.array(run.scenario.q0) + run.varied["goal_joint_offset"]
    kin = paper_model.kinematics(paper_model.configuration(q))
    assert np.allclose(run.scenario.target_pose[:3], kin.ee_position, atol=1e-12)
    start = paper_model.kinematics(paper_model.configuration(run.scenario.q0)).ee_position
    distance = np.linalg.norm(kin.ee_position - start)
    # The free-floating arm reaches it: what is left at the end is the discrete tracking lag, which
    # shrinks as the same manoeuvre is flown slower (2 s -> 10 s: ~T^-2), to under 1 % of the way.
    errors = []
    for duration in (2.0, 10.0):
        base = Scenario(duration=duration, control_period=0.1, window=(0.1 * duration, 0.9 * duration))
        slow = SweepPlan(plan.robot, (base,), ({},), (Variant("pinv", "pinv"),), plan.random)
        errors.append(PlanWorker(slow).run_one(0)["summary"]["final_position_error"])
    assert errors[1] < errors[0] / 5
    assert errors[1] < 0.01 * distance


def test_run_is_reproducible_from_plan_and_index_in_another_process(paper_model):
    plan = short_plan(paper_model, count=2)
    here = [PlanWorker(plan).run_one(i) for i in (0, 3, 7)]
    # A different process order and a plan that went through pickling (as to a pool worker).
    again = PlanWorker(pickle.loads(pickle.dumps(plan)))
    there = [again.run_one(i) for i in (7, 3, 0)][::-1]
    for a, b in zip(here, there):
        assert a["scenario"] == b["scenario"] and a["varied"] == b["varied"]
        assert motion(a["summary"]) == motion(b["summary"])


def test_without_random_goals_the_grid_point_runs_as_given(paper_model):
    base = Scenario(duration=2.0, control_period=0.1, window=(0.2, 1.8))
    plan = SweepPlan(paper_model.robot, (base,), ({},), (Variant("gpm", "gpm"),))
    assert plan.runs_total == 1 and plan.control_steps() == 20
    run = plan.run(0, paper_model)
    assert run.scenario == base and run.draw is None and run.varied == {}


def test_failed_run_is_a_row_with_an_error_not_an_exception(paper_model):
    bad = Scenario(duration=2.0, control_period=0.1, window=(0.2, 1.8), q0=(0.0, 0.0, 0.0))  # 3 of 7 joints
    worker = PlanWorker(SweepPlan(paper_model.robot, (bad,), ({},), (Variant("pinv", "pinv"),)))
    result = worker.run_one(0)
    assert result["summary"] is None and "q0" in result["error"]


COULOMB = FrictionRange("coulomb", 0.5, 1.5)
SIGMA0 = FrictionRange("sigma0", 1e3, 1e5, "log")


def test_friction_draws_fill_their_ranges_linearly_or_in_log(paper_model):
    plan = short_plan(paper_model, count=400, grid=(0.0035,), friction=(COULOMB, SIGMA0))
    runs = [plan.run(2 * d, paper_model) for d in range(400)]
    coulomb = np.array([r.scenario.friction.coulomb for r in runs])
    sigma0 = np.array([r.scenario.friction.sigma0 for r in runs])
    assert np.all((0.5 <= coulomb) & (coulomb <= 1.5)) and np.all((1e3 <= sigma0) & (sigma0 <= 1e5))
    # U[0.5, 1.5]: mean 1, sd 1/sqrt(12) = 0.29, so the mean of 400 is within 0.06 of 1 at 4 sigma.
    assert abs(coulomb.mean() - 1.0) < 0.06 and 0.25 < coulomb.std() < 0.33
    # Log-uniform over two decades: log10 is U[3, 5], half below 1e4 (a linear draw puts 9 % there).
    assert abs(np.log10(sigma0).mean() - 4.0) < 0.12 and 0.4 < np.mean(sigma0 < 1e4) < 0.6
    # Each run's scenario is the grid point's with the drawn parameters, and the row says what was drawn.
    assert runs[0].varied["friction.coulomb"] == runs[0].scenario.friction.coulomb
    assert runs[0].scenario.friction.stiction == 1.5 and runs[0].scenario.stribeck_velocity == 0.0035
    assert plan.run(1, paper_model).scenario == runs[0].scenario  # paired: the other variant, same scenario


def test_a_friction_draw_depends_on_seed_draw_and_parameter_only(paper_model):
    both = short_plan(paper_model, count=10, friction=(COULOMB, SIGMA0))
    alone = short_plan(paper_model, count=3, friction=(COULOMB,))
    reordered = short_plan(paper_model, count=3, friction=(SIGMA0, COULOMB))
    goals_only = short_plan(paper_model, count=3)
    for d in range(3):
        a, b, c = (p.run(2 * d, paper_model).scenario for p in (both, alone, reordered))
        # Adding a range, reordering the ranges or changing count leaves a parameter's draw as it was ...
        assert a.friction.coulomb == b.friction.coulomb == c.friction.coulomb
        assert a.friction.sigma0 == c.friction.sigma0
        # ... and the goals as they were without any friction range.
        assert a.target_pose == goals_only.run(2 * d, paper_model).scenario.target_pose
    # Common random numbers across the grid; another seed draws other values.
    assert both.run(0, paper_model).scenario.friction == both.run(20, paper_model).scenario.friction
    other = short_plan(paper_model, seed=8, friction=(COULOMB,))
    assert other.run(0, paper_model).scenario.friction.coulomb != alone.run(0, paper_model).scenario.friction.coulomb


def test_friction_only_draws_keep_the_target_and_rerun_identically_elsewhere(paper_model):
    plan = short_plan(paper_model, count=2, grid=(0.0035,), friction=(COULOMB,), goal_offset=None)
    run = plan.run(2, paper_model)
    assert run.scenario.target_pose == plan.grid[0].target_pose and "goal_joint_offset" not in run.varied
    here = PlanWorker(plan).run_one(2)
    there = PlanWorker(pickle.loads(pickle.dumps(plan))).run_one(2)
    assert here["scenario"] == there["scenario"] and motion(here["summary"]) == motion(there["summary"])
    # The drawn friction acts on the motion: the same manoeuvre with the grid point's friction differs.
    plain = SweepPlan(plan.robot, plan.grid, plan.grid_values, plan.variants)
    assert motion(PlanWorker(plain).run_one(0)["summary"]) != motion(here["summary"])


@pytest.mark.parametrize("ranges, field", [
    ((FrictionRange("coulomb", 0.5, 2.0),), "stiction"),  # T_c = 2 > T_s = 1.5 at a corner
    ((FrictionRange("stiction", 0.5, 2.0),), "stiction"),  # T_s = 0.5 < T_c = 1
    ((FrictionRange("coulomb", 0.5, 1.2), FrictionRange("stiction", 1.1, 2.0)), "stiction"),  # (1.2, 1.1)
])
def test_friction_ranges_invalid_at_a_corner_are_refused_before_any_run(paper_model, ranges, field):
    with pytest.raises(FrictionParameterError) as caught:
        short_plan(paper_model, friction=ranges)
    assert caught.value.field == field and "corner" in str(caught.value)


def test_friction_range_checks_its_own_values():
    for bad in (dict(name="mode", low=0.0, high=1.0), dict(name="coulomb", low=2.0, high=1.0),
                dict(name="sigma1", low=0.0, high=1.0, scale="log"), dict(name="coulomb", low=0.5, high=float("nan"))):
        with pytest.raises(FrictionParameterError):
            FrictionRange(**bad)
    assert FrictionRange("sigma0", 1e3, 1e5, "log").value(0.5) == pytest.approx(1e4)
    assert FrictionRange("coulomb", 0.5, 1.5).value(0.25) == 0.75


def test_a_worker_builds_its_model_once_not_per_run(paper_model, monkeypatch):
    import solvers.sweep.worker as worker_module

    built = []

    class CountedModel(worker_module.FreeFloatingModel):
        def __init__(self, *args, **kwargs):
            built.append(1)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(worker_module, "FreeFloatingModel", CountedModel)
    worker = PlanWorker(short_plan(paper_model, count=2, grid=(0.0035,)))
    results = worker.execute(range(4))
    assert len(built) == 1 and [r["run_index"] for r in results] == [0, 1, 2, 3]
    assert all(r["error"] is None for r in results)
