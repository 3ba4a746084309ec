"""Sweeps: many scenarios x several resolver variants, with paired statistics.

    from solvers.sweep import SweepPlan, Variant, RandomDraws, FrictionRange, PlanWorker, paired_statistics

    plan = SweepPlan(robot, grid=(Scenario(),), grid_values=({},),
                     variants=(Variant("gpm", "gpm"), Variant("qp", "qp")),
                     random=RandomDraws(50, seed=1, friction=(FrictionRange("coulomb", 0.5, 1.5),)))
    rows = PlanWorker(plan).execute(range(plan.runs_total))
    paired_statistics(rows, plan.labels)

Modules: :mod:`.plan` (runs from their index, reproducibly), :mod:`.worker` (the model built once
per process; run -> result), :mod:`.statistics` (paired differences, bootstrap CI, win rate).
Where the runs execute (process pool, Ray) and where rows are kept is the service's business.
"""

from .plan import RANDOM_FRICTION_PARAMETERS, FrictionRange, RandomDraws, Run, SweepPlan, Variant, reachable_pose
from .statistics import (
    STATISTIC_METRICS,
    difference_statistics,
    metric_values,
    paired_statistics,
)
from .worker import PlanWorker

__all__ = [
    "FrictionRange", "PlanWorker", "RANDOM_FRICTION_PARAMETERS", "RandomDraws", "Run", "STATISTIC_METRICS",
    "SweepPlan", "Variant", "difference_statistics", "metric_values", "paired_statistics", "reachable_pose",
]
