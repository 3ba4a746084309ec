"""The simulation wire models state the simulator's names, bounds and defaults as literals (schemas
imports no numerics): they must be the simulator's own."""

from schemas import simulation as wire
from solvers.simulation.plants import PLANTS
from solvers.simulation.plants.servo import BANDWIDTH_RANGE, COMMAND_PROFILES, DQ_NOW_SOURCES, TORQUE_LIMIT_RANGE
from solvers.simulation.scenario import MAX_PHYSICS_STEPS, MIN_PHYSICS_STEP, Scenario


def test_plant_names_bounds_and_defaults_match_the_simulator():
    assert wire.PLANTS == tuple(PLANTS)
    assert wire.COMMAND_PROFILES == tuple(COMMAND_PROFILES)
    assert wire.DQ_NOW_SOURCES == tuple(DQ_NOW_SOURCES)
    assert wire.BANDWIDTH_RANGE == tuple(BANDWIDTH_RANGE)
    assert wire.TORQUE_LIMIT_RANGE == tuple(TORQUE_LIMIT_RANGE)
    assert (wire.MIN_PHYSICS_STEP, wire.MAX_PHYSICS_STEPS) == (MIN_PHYSICS_STEP, MAX_PHYSICS_STEPS)
    scenario = Scenario()
    assert wire._PAPER.physics_step == scenario.physics_step
    assert wire._PAPER.servo.bandwidth == scenario.servo.bandwidth
    assert wire._PAPER.servo.torque_limit == scenario.servo.torque_limit
    assert wire._PAPER.servo.inertia_refresh == scenario.servo.inertia_refresh


def test_limit_defaults_match_the_safety_layer():
    from schemas import limits as wire_limits
    from solvers import limits

    assert wire_limits.DEFAULT_CONTROL_PERIOD == limits.DEFAULT_CONTROL_PERIOD
    assert wire_limits.DEFAULT_POSITION_GAIN == limits.DEFAULT_POSITION_GAIN
    assert wire_limits.MIN_CONTROL_PERIOD == limits.MIN_CONTROL_PERIOD


def test_goal_tolerance_defaults_match_the_simulator():
    scenario = Scenario()
    assert wire._PAPER.goal_position_tolerance == scenario.goal_position_tolerance
    assert wire._PAPER.goal_orientation_tolerance == scenario.goal_orientation_tolerance


def test_plan_search_block_is_the_planners_settings():
    from schemas import plans as wire_plans
    from solvers.parameters import planning

    defaults, search = planning.SearchSettings(), wire_plans.PlanSearch()
    assert search.model_dump() == {name: getattr(defaults, name) for name in search.model_dump()}
    assert set(search.model_dump()) == {"beam_width", "grid", "passes", "torque_ratio"}  # cell: not on the wire
    schema = wire_plans.PlanSearch.model_json_schema()["properties"]
    assert (schema["beam_width"]["maximum"], schema["grid"]["maximum"], schema["passes"]["maximum"]) == (
        planning.MAX_BEAM_WIDTH, planning.MAX_GRID, len(planning.TORQUE_PRICES))
    from solvers.parameters.qp import QpParameters

    assert wire_plans.PlanRequest().max_acceleration == QpParameters().max_acceleration
