"""Planning the whole manoeuvre: the null-space motion with the least time below v_s.

A resolver decides one step at a time; a ground station knows the whole path before the first
command. :func:`plan_manoeuvre` searches the null-space motion of a scenario closed loop (each
candidate carries its own simulated state through the kinematics, the CLIK twist and the
momentum-conserving base motion) for the least time below v_s with every joint's command changing
by at most a_max h per step, the task met exactly, within the joint limits and within torque
bounds relative to the plain pinv motion; the qp's ``plan`` sign policy follows the plan
(:mod:`solvers.resolvers.qp.planned`), on any plant.

    from solvers.planning import plan_manoeuvre
    plan = plan_manoeuvre(model, Scenario(), max_acceleration=0.05)
    plan.summary["low_speed_fraction"], plan.commands, plan.search

Modules: :mod:`solvers.parameters.planning` (the search's knobs and caps), :mod:`.problem` (what does not depend on
the motion), :mod:`.states` (each candidate's state at a step), :mod:`.windows` (where its command
may go), :mod:`.objective` (what is minimised), :mod:`.beam` (one pass), :mod:`.planner` (the
passes and the choice), :mod:`.plan` (the result), :mod:`.follower` (replaying it). docs/qp.md
has the choices and measurements.
"""

from .follower import PlanFollower, PlannedPath
from .plan import PassReport, Plan, SearchReport
from .planner import follows_plans, plan_for_resolver, plan_manoeuvre, plan_problem
from ..parameters.planning import (
    MAX_BEAM_WIDTH,
    MAX_EVALUATIONS,
    MAX_GRID,
    MAX_PLAN_STEPS,
    TORQUE_PRICES,
    PlanSettingsError,
    SearchSettings,
)

__all__ = [
    "MAX_BEAM_WIDTH",
    "MAX_EVALUATIONS",
    "MAX_GRID",
    "MAX_PLAN_STEPS",
    "TORQUE_PRICES",
    "PassReport",
    "Plan",
    "PlanFollower",
    "PlanSettingsError",
    "PlannedPath",
    "SearchReport",
    "SearchSettings",
    "follows_plans",
    "plan_for_resolver",
    "plan_manoeuvre",
    "plan_problem",
]
