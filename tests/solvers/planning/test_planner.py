"""The planner against exhaustive search and the simulator (physics), not against its own code.

* On a short manoeuvre the beam's optimum over its grid equals an exhaustive search over the same
  grid, each sequence run through the simulator (kinematic plant) with a resolver that picks the
  grid point from the state it is given, and its objective computed from the simulator's series:
  the band from the joint rates, the torques from the plant's drive torques less friction.
* A run following a plan on the kinematic plant gives the plan's commands; the search's own
  closed-loop prediction of its commands is the simulator's.
* Every step of every plan keeps every joint's rate change within a_max h, the window ramps
  included (hypothesis).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solvers.band import limit_box
from solvers.model import FreeFloatingModel
from solvers.planning import PlanSettingsError, SearchSettings, plan_manoeuvre
from solvers.planning.beam import search_pass
from solvers.planning.objective import Prices
from solvers.planning.plan import Plan
from solvers.planning.problem import BRAKE_FRACTION, PlanProblem
from solvers.resolvers import make_resolver, resolve
from solvers.resolvers.base import FLOOR_TOLERANCE, Resolution
from solvers.resolvers.qp import QpParameters
from solvers.resolvers.qp.constraints import null_coordinate
from solvers.resolvers.qp.constraints import slew_window
from solvers.simulation import Scenario, ScenarioError, simulate
from solvers.stepping import window_weights
from solvers.sweep.plan import reachable_pose

A_MAX, BLEND, GRID = 0.05, 0.2, 3
PRICES = Prices(variation=0.01, excess=0.3, peak=0.5)


@pytest.fixture(scope="module")
def model():
    return FreeFloatingModel()


def short_scenario(model, offset: float = 0.002) -> Scenario:
    """1 s, window [0.4, 0.6] s with 0.2 s ramps: five samples with a weight > 0 (0.5, 1, 1, 1, 0.5)."""
    base = Scenario(duration=1.0, window=(0.4, 0.6), window_blend=BLEND)
    return base.with_changes(target_pose=reachable_pose(model, base, offset * np.array([1, -1, 1, -1, 1, -1, 1])))


class GridReplay:
    """Picks, at each optimised step, point ``choices[i]`` of the grid across the window the
    planner's docs define (the plan lane's slew window of the command within the box, and the
    ramp-out brake), from the state the simulator hands it."""

    name = "grid"

    def __init__(self, choices, weights, reach):
        self.choices, self.weights, self.reach = list(choices), weights, reach
        self.steps = [int(k) for k in np.flatnonzero(weights > 0.0)]
        full = np.flatnonzero(weights >= 1.0)[-1]
        self.ramp_out = [j for j in range(full + 1, len(weights))][:int(np.argmax(weights[full + 1:] <= 0.0)) + 1]
        self.parameters = QpParameters()
        self.calls = 0

    def _brake(self, k, extent):
        ahead = [j for j in self.ramp_out if j >= k]
        return min((self.weights[j] * extent + (j - k) * BRAKE_FRACTION * self.reach for j in ahead), default=math.inf)

    def resolve(self, task) -> Resolution:
        k, w = self.steps[self.calls], float(self.weights[self.steps[self.calls]])
        choice = self.choices[self.calls]
        self.calls += 1
        n, p, now = task.pinv.null_vector.tolist(), task.particular.tolist(), task.dq_now.tolist()
        box = limit_box(n, p, task.bounds.upper.tolist(), task.bounds.lower.tolist())
        lo, hi = slew_window(null_coordinate(n, now, p), n, p, now, self.reach, (w * box[0], w * box[1]))
        b_lo, b_hi = max(lo, -self._brake(k, max(-box[0], 0.0))), min(hi, self._brake(k, max(box[1], 0.0)))
        if b_lo > b_hi:
            b_lo = b_hi = min(max(0.0, lo), hi)
        zeta = b_lo + (b_hi - b_lo) * np.linspace(0.0, 1.0, GRID)[choice]
        return Resolution(task.particular + (zeta / w) * task.pinv.null_vector)


def objective_of(result, scenario, prices: Prices) -> float:
    """J of solvers.planning.objective from the simulator's series alone."""
    s, h = result.series, scenario.control_period
    t, dq = s["t"], s["dq"]
    inside = (t >= scenario.window[0] - 1e-9 * h) & (t <= scenario.window[1] + 1e-9 * h)
    steps = inside[1:] & inside[:-1]
    floors = scenario.stribeck_velocity * (1.0 - FLOOR_TOLERANCE)
    drive = s["tau"] - s["friction"]  # the kinematic plant's torque without friction
    band = float((np.abs(dq[inside]) < floors).sum())
    variation = float(np.abs(np.diff(drive, axis=0))[steps].sum())
    excess = float(np.maximum(np.abs(drive[inside]).max(axis=1) - prices.peak, 0.0).sum())
    speed = float(((dq / np.deg2rad(10.0)) ** 2).sum())
    return band + prices.variation * variation + prices.excess * excess + 1e-3 * speed


@pytest.fixture(scope="module")
def exhaustive(model):
    """Every grid sequence of the short manoeuvre through the simulator: (J, commands) each."""
    scenario = short_scenario(model)
    weights = window_weights(np.arange(scenario.steps + 1) * scenario.control_period, scenario.window, BLEND,
                             scenario.control_period)
    reach = A_MAX * scenario.control_period
    runs = []
    for choices in itertools.product(range(GRID), repeat=int((weights > 0).sum())):
        result = simulate(model, scenario, GridReplay(choices, weights, reach))
        change = np.abs(np.diff(result.series["dq_cmd"], axis=0)).max()
        runs.append((objective_of(result, scenario, PRICES), result.series["dq_cmd"], change <= reach * (1 + 1e-9)))
    return scenario, runs


def _best(runs):
    kept = [run for run in runs if run[2]]  # sequences that keep the slew bound (the beam's F = 0)
    return min(kept, key=lambda run: run[0])


@pytest.mark.parametrize("cell", [0.0, 1.0], ids=["no merging, beam over every sequence", "default merging"])
def test_the_beams_optimum_equals_an_exhaustive_search_over_its_grid(model, exhaustive, cell):
    scenario, runs = exhaustive
    assert len(runs) == GRID ** 5 and len({round(run[0], 9) for run in runs}) > 50  # a real choice
    best_j, best_commands, _ = _best(runs)
    problem = PlanProblem.build(model, scenario, model.limits, A_MAX)
    found = search_pass(problem, SearchSettings(beam_width=512, grid=GRID, cell=cell), PRICES)
    assert found.terms.infeasible == 0.0
    assert found.objective == pytest.approx(best_j, rel=1e-9, abs=1e-9)
    assert np.abs(found.commands - best_commands).max() < 1e-12
    assert min(run[0] for run in runs) <= best_j  # no unslewed sequence is better by hiding it


def test_a_run_following_a_plan_on_the_kinematic_plant_gives_the_plans_commands(model):
    scenario = short_scenario(model).with_changes(duration=6.0, window=(1.5, 4.5), window_blend=0.6)
    plan = plan_manoeuvre(model, scenario, settings=SearchSettings(beam_width=16, grid=3))
    follower = make_resolver("qp", QpParameters(sign_policy="plan"))
    run = simulate(model, scenario, follower, plan=plan)
    assert np.abs(run.series["dq_cmd"] - plan.commands).max() <= 1e-12
    assert np.abs(run.series["q"] - plan.q).max() <= 1e-12
    chosen = plan.search.passes[plan.search.chosen]
    reference = plan.search.reference
    problem = PlanProblem.build(model, scenario, model.limits, A_MAX)
    prices = Prices(chosen.price / reference["torque_variation"], 10.0 / reference["peak_tau"],
                    plan.search.bounds["peak_tau"])
    predicted = search_pass(problem, SearchSettings(beam_width=16, grid=chosen.grid), prices)
    assert np.abs(predicted.commands - plan.commands).max() < 1e-12  # the search's closed loop is the simulator's
    assert predicted.terms.band == round(plan.summary["low_speed_fraction"] * scenario.joint_stribeck_velocity(7).size
                                         * int(problem.inside.sum()))
    again = plan_manoeuvre(model, scenario, settings=SearchSettings(beam_width=16, grid=3))
    assert np.array_equal(again.commands, plan.commands)  # deterministic
    assert np.array_equal(Plan.from_dict(plan.to_dict()).answers, plan.answers, equal_nan=True)


def test_without_a_plan_the_plan_policy_answers_as_interval(model):
    rng = np.random.default_rng(5)
    plan_qp, interval_qp = make_resolver("qp", QpParameters(sign_policy="plan")), make_resolver("qp")
    q = model.configuration(Scenario().q0)
    jacobian = model.generalized_jacobian(q)
    for _ in range(20):
        twist, now = rng.normal(scale=0.05, size=6), rng.normal(scale=0.01, size=7)
        a = resolve(plan_qp, jacobian, twist, now, 3.5e-3, period=0.1)
        b = resolve(interval_qp, jacobian, twist, now, 3.5e-3, period=0.1)
        assert np.array_equal(a.dq, b.dq)


def _random_plan(model, offset, seed, a_max, period, grid, width, ratio):
    base = Scenario(duration=20.0, control_period=period, window_blend=1.0)
    offsets = np.random.default_rng(seed).uniform(-offset, offset, 7)
    scenario = base.with_changes(target_pose=reachable_pose(model, base, offsets))
    plan = plan_manoeuvre(model, scenario, max_acceleration=a_max,
                          settings=SearchSettings(beam_width=width, grid=grid, torque_ratio=ratio, passes=2))
    return scenario, plan, np.abs(np.diff(plan.commands, axis=0)) / period


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(offset=st.floats(0.05, 0.3), seed=st.integers(0, 50), a_max=st.floats(0.02, 0.2),
       period=st.sampled_from([0.1, 0.2]), grid=st.integers(2, 5), width=st.integers(8, 24),
       ratio=st.sampled_from([None, 3.0]))
def test_every_step_of_every_plan_keeps_the_slew_bound(model, offset, seed, a_max, period, grid, width, ratio):
    scenario, plan, change = _random_plan(model, offset, seed, a_max, period, grid, width, ratio)
    assert change.max() <= a_max * (1.0 + 1e-9)  # every step, every joint, ramps included
    assert plan.search.passes[plan.search.chosen].slew_violations == 0
    assert plan.summary["max_task_residual"] < 1e-9 and plan.summary["statuses"]["failed"] == 0
    lower, upper = zip(*(problem_box(model, scenario, q) for q in plan.q))
    assert np.all(plan.commands >= np.array(lower) - 1e-12) and np.all(plan.commands <= np.array(upper) + 1e-12)


def test_a_greedy_beam_that_corners_itself_at_a_speed_limit_reports_every_step_it_breaks():
    # beam width 1: no alternative once joint 0 rides its 10 deg/s limit while the task moves on
    _, plan, change = _random_plan(FreeFloatingModel(), 0.2468, 41, 0.0631, 0.2, 5, 1, None)
    broken = int(np.count_nonzero(change.max(axis=1) > 0.0631 * (1.0 + 1e-9)))
    assert broken > 0 and plan.search.passes[plan.search.chosen].slew_violations == broken


def problem_box(model, scenario, q):
    from solvers.limits import velocity_bounds

    bounds = velocity_bounds(model.limits, q, scenario.control_period, scenario.position_limit_gain)
    return bounds.lower, bounds.upper


@pytest.mark.parametrize("settings_, field", [
    ({"beam_width": 0}, "beam_width"), ({"beam_width": 513}, "beam_width"), ({"grid": 1}, "grid"),
    ({"grid": 10}, "grid"), ({"passes": 6}, "passes"), ({"torque_ratio": 0.5}, "torque_ratio"),
    ({"cell": -1.0}, "cell"),
])
def test_search_settings_beyond_their_caps_name_the_field(settings_, field):
    with pytest.raises(PlanSettingsError) as caught:
        SearchSettings(**settings_)
    assert caught.value.field == field


def test_a_plan_too_large_or_of_another_task_names_the_field(model):
    with pytest.raises(PlanSettingsError) as caught:
        plan_manoeuvre(model, Scenario(control_period=0.001))
    assert caught.value.field == "duration"
    with pytest.raises(PlanSettingsError) as caught:
        plan_manoeuvre(model, Scenario(control_period=0.01), settings=SearchSettings(beam_width=512))
    assert caught.value.field == "beam_width"
    with pytest.raises(ScenarioError) as caught:
        plan_manoeuvre(model, Scenario(task="position"))
    assert caught.value.field == "task"
    with pytest.raises(ScenarioError) as caught:
        plan_manoeuvre(model, Scenario(stribeck_velocity=(3e-3,) * 6 + (4e-3,)))
    assert caught.value.field == "stribeck_velocity"
    with pytest.raises(PlanSettingsError) as caught:
        plan_manoeuvre(model, Scenario(), max_acceleration=0.0)
    assert caught.value.field == "max_acceleration"
