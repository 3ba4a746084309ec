"""Plan the whole manoeuvre: the least time below v_s within the slew and torque bounds.

1. **Reference**: the scenario run with plain pinv (the simulator, kinematic plant): its peak
   |tau| P_0 and torque variation V_0 over the window set the prices and, with ``torque_ratio``
   r, the bounds peak <= r P_0 and variation <= r V_0 (:mod:`.objective`).
2. **Passes**: at each torque price c of :data:`solvers.parameters.planning.TORQUE_PRICES` in rising order, one
   closed-loop beam over the whole run (:mod:`.beam`), then the simulator's run of the scenario on
   the kinematic plant following its answers (the qp's ``plan`` policy, through the same stepper
   as every run): the pass's measured peak, variation and share below v_s. The first pass within
   the bounds ends the ladder; when it spends more than :data:`CLIFF` times the time below v_s of
   the pass at the price before it (a cliff: a higher price smooths more than the bounds need),
   the price between the two is bisected :data:`solvers.parameters.planning.REFINEMENTS` times (geometric mean).
3. **A finer grid**: the price of the pass that step 4 would keep is tried once more with
   ``grid + 2`` children per step (:attr:`solvers.parameters.planning.SearchSettings.finer_grid`): the beam's
   choices are discrete and another grid reaches another path (measured on the 20 goals of
   bench/band_goals.py: 4.69 -> 3.90 % below v_s on goal 5, 5.28 -> 4.11 % on goal 16, within the
   bounds; on others the first grid's plan stays the better).
4. **Choice**: the pass within the bounds (every pass, without bounds) with the least time below
   v_s, then the least torque variation; when none is within them, the one closest to them (the
   least of max(peak / (r P_0), variation / (r V_0))), then the least time below v_s.

The plan is deterministic for a given input: the beam breaks ties by order, nothing is random.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..resolvers import make_resolver
from ..resolvers.qp import QpParameters, QpResolver
from ..robot import JointLimits
from ..simulation.runner import simulate
from ..simulation.scenario import Scenario
from .beam import PassResult, search_pass
from .follower import PlannedPath
from .objective import PEAK_PRICE, Prices
from .plan import PassReport, Plan, SearchReport
from .problem import PlanProblem
from ..parameters.planning import REFINEMENTS, PlanSettingsError, SearchSettings

#: A first pass within the bounds is refined when it spends more than this times the time below
#: v_s of the pass before it (measured on the paper path: 0.67 % within against 0.63 % over the
#: bounds, 1.07x, is no cliff worth three more passes; goal 11 of bench/band_goals.py: 8.3 % against
#: 2.9 %, refined to 4.65 % within the bounds).
CLIFF = 1.25
#: Smallest P_0 and V_0 the prices divide by, N m (a motion with no torque at all).
_TORQUE_FLOOR = 1e-3


def follows_plans(resolver) -> bool:
    """Whether ``resolver`` follows a plan of the run (the qp's ``plan`` sign policy)."""
    return getattr(getattr(resolver, "parameters", None), "sign_policy", None) == "plan"


def plan_for_resolver(model, scenario: Scenario, resolver, *, limits: JointLimits | None = None,
                      progress: Callable[[float], None] | None = None,
                      should_stop: Callable[[], bool] | None = None) -> Plan:
    """The plan a run of ``resolver`` (qp, ``plan`` policy) follows: its ``max_acceleration``, the
    default :class:`SearchSettings`."""
    return plan_manoeuvre(model, scenario, max_acceleration=resolver.parameters.max_acceleration, limits=limits,
                          progress=progress, should_stop=should_stop)


def plan_manoeuvre(model, scenario: Scenario, *, max_acceleration: float = 0.05,
                   limits: JointLimits | None = None, settings: SearchSettings | None = None,
                   progress: Callable[[float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None) -> Plan:
    """The :class:`~.plan.Plan` of ``scenario`` (module docstring).

    Raises :class:`solvers.simulation.ScenarioError` or :class:`solvers.parameters.planning.PlanSettingsError`
    naming the field for a scenario the planner cannot take or a search too large, and
    :class:`solvers.simulation.SimulationCancelled` when ``should_stop()`` turns true.
    """
    started = time.perf_counter()
    settings = settings or SearchSettings()
    limits = model.limits if limits is None else limits
    problem = plan_problem(model, scenario, settings, max_acceleration, limits)
    reference = simulate(model, problem.scenario, make_resolver("pinv"), limits=limits).summary
    peak0 = max(max(reference["peak_tau"]), _TORQUE_FLOOR)
    variation0 = max(sum(reference["torque_total_variation"]), _TORQUE_FLOOR)
    ratio = settings.torque_ratio
    bound = None if ratio is None else {"peak_tau": ratio * peak0, "torque_variation": ratio * variation0}
    follower = QpResolver(QpParameters(sign_policy="plan", max_acceleration=max_acceleration))
    runs, reports = [], []

    def run_pass(price: float, grid: int = settings.grid) -> PassReport:
        prices = Prices(price / variation0, PEAK_PRICE / peak0, math.inf if bound is None else bound["peak_tau"])
        done = len(reports)
        scaled = None if progress is None else (lambda f: progress(min(1.0, (done + f) / settings.most_passes)))
        run, report = _pass(problem, replace(settings, grid=grid), prices, price, bound, follower, scaled,
                            should_stop)
        runs.append(run)
        reports.append(report)
        return report

    _ladder(settings.prices, run_pass)
    if settings.finer_grid is not None:  # the kept price once more, with finer choices per step
        run_pass(reports[_choose(reports, bound)].price, settings.finer_grid)
    chosen = _choose(reports, bound)
    search = SearchReport(settings.beam_width, settings.grid, settings.cell, ratio,
                          {"low_speed_fraction": reference["low_speed_fraction"], "peak_tau": peak0,
                           "torque_variation": variation0}, bound, reports, chosen, time.perf_counter() - started)
    answers, result = runs[chosen]
    series = result.series
    return Plan(model.robot.name, problem.scenario, problem.max_acceleration, problem.window_blend, series["t"],
                answers, series["dq_cmd"], series["q"], series["window_weight"], result.summary, search)


def plan_problem(model, scenario: Scenario, settings: SearchSettings, max_acceleration: float,
                 limits: JointLimits) -> PlanProblem:
    """The :class:`~.problem.PlanProblem` of a plan request, checked: a scenario the planner cannot
    take or a search beyond the caps raises the error naming the field before any search."""
    if not (max_acceleration > 0.0 and math.isfinite(max_acceleration)):
        raise PlanSettingsError("max_acceleration", f"must be a finite number > 0, got {max_acceleration!r}")
    problem = PlanProblem.build(model, scenario, limits, max_acceleration)
    settings.check_size(problem.samples)
    return problem


def _pass(problem: PlanProblem, settings: SearchSettings, prices: Prices, price: float, bound, follower,
          progress, should_stop):
    """((answers, the simulator's run following them), :class:`PassReport`) of one price."""
    started = time.perf_counter()
    found: PassResult = search_pass(problem, settings, prices, should_stop, progress)
    result = simulate(problem.model, problem.scenario, follower, limits=problem.limits,
                      plan=PlannedPath(found.answers), should_stop=should_stop)
    summary = result.summary
    peak, variation = max(summary["peak_tau"]), sum(summary["torque_total_variation"])
    change = np.abs(np.diff(result.series["dq_cmd"], axis=0)).max(axis=1, initial=0.0)
    violations = int(np.count_nonzero(change > problem.reach * (1.0 + 1e-9)))
    within = bound is None or (peak <= bound["peak_tau"] * (1.0 + 1e-9)
                               and variation <= bound["torque_variation"] * (1.0 + 1e-9))
    report = PassReport(price, settings.grid, found.objective, float(found.terms.band), summary["low_speed_fraction"],
                        peak, variation, within, violations, found.evaluations, time.perf_counter() - started)
    return (found.answers, result), report


def _ladder(prices, run_pass: Callable[[float], PassReport]) -> None:
    """The passes of the module docstring, step 2: the prices in rising order up to the first plan
    within the bounds; then, when that plan spends more than CLIFF times the time below v_s of the
    pass below it (a cliff between two prices), REFINEMENTS bisections of the price between them
    (geometric)."""
    below = None
    for price in prices:
        report = run_pass(price)
        if report.within_bounds:
            break
        below = report
    else:
        return
    if below is None or report.low_speed_fraction <= CLIFF * below.low_speed_fraction:
        return
    low, high = below.price, report.price
    for _ in range(REFINEMENTS):
        middle = math.sqrt(low * high)
        if run_pass(middle).within_bounds:
            high = middle
        else:
            low = middle


def _choose(reports: list[PassReport], bound) -> int:
    """The pass kept (module docstring, step 3)."""
    within = [i for i, report in enumerate(reports) if report.within_bounds]
    if within:
        return min(within, key=lambda i: (reports[i].low_speed_fraction, reports[i].torque_variation, i))

    def distance(i: int):
        report = reports[i]
        over = max(report.peak_tau / bound["peak_tau"], report.torque_variation / bound["torque_variation"])
        return over, report.low_speed_fraction, i

    return min(range(len(reports)), key=distance)
