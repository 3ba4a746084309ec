"""``stribeck plan``: plan a whole manoeuvre from the command line (``POST /v1/plan``'s planner).

The scenario options are ``stribeck simulate``'s (:mod:`service.simulation_cli`); the search's
knobs are ``POST /v1/plan``'s ``search`` block, checked by the same wire model. The command plans
(:func:`solvers.planning.plan_manoeuvre`), prints the plan's summary (the simulator's metrics of
its run on the kinematic plant) beside the pinv reference it was bounded by, and a table of the
passes searched. ``--json`` writes the plan as ``POST /v1/plan`` answers it (without an id),
``--csv`` and ``--plot`` the simulator's run of the plan (every series). Exit status as
``stribeck simulate``: 0 done, 2 invalid input, 1 failure, 3 the plan does not reach the goal.
"""

from __future__ import annotations

import argparse
import copy
import json
from typing import Any

from pydantic import ValidationError
from rich.console import Console
from rich.table import Table

from schemas.plans import PlanSearch
from solvers.planning import PlanSettingsError, SearchSettings, plan_manoeuvre
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import ScenarioError, simulate

from . import simulation_cli
from .simulation_cli import (
    _add_scenario_options,
    _replaced_when_written,
    _write_outputs,
    check_outputs,
    goal_misses,
    markdown_table,
    model_from_args,
    scenario_from_args,
    summary_table,
)

#: (label, PassReport attribute, format) of the passes table.
PASS_COLUMNS = (
    ("price", "price", "{:.3g}"), ("grid", "grid", "{:d}"), ("band (joint-samples)", "band", "{:.0f}"), ("below v_s", "low_speed_fraction", "{:.2%}"),
    ("peak |tau| (N m)", "peak_tau", "{:.3g}"), ("torque variation (N m)", "torque_variation", "{:.4g}"),
    ("within bounds", "within_bounds", "{}"), ("slew violations", "slew_violations", "{:d}"),
    ("evaluations", "evaluations", "{:d}"), ("time (s)", "wall_time_s", "{:.2f}"),
)


def search_settings(args: argparse.Namespace) -> SearchSettings:
    """The ``search`` block the flags give, checked as POST /v1/plan checks it."""
    block: dict[str, Any] = {name: getattr(args, name) for name in ("beam_width", "grid", "passes")
                             if getattr(args, name) is not None}
    if args.torque_ratio is not None:
        block["torque_ratio"] = args.torque_ratio
    if args.no_torque_bounds:
        block["torque_ratio"] = None
    try:
        search = PlanSearch(**block)
    except ValidationError as exc:
        error = exc.errors()[0]
        raise ScenarioError(f"--{str(error['loc'][0]).replace('_', '-')}", error["msg"]) from None
    return SearchSettings(**search.model_dump())


def _passes_table(plan, markdown: bool):
    rows = [[str(i), *(fmt.format(getattr(report, name)) for _, name, fmt in PASS_COLUMNS)]
            for i, report in enumerate(plan.search.passes)]
    header = ["pass", *(label for label, _, _ in PASS_COLUMNS)]
    if markdown:
        lines = ["| " + " | ".join(header) + " |", "|" + "---:|" * len(header)]
        return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])
    table = Table(title=f"passes (kept: {plan.search.chosen}; bounds {plan.search.bounds}; "
                        f"{plan.search.wall_time_s:.1f} s)")
    for label in header:
        table.add_column(label, justify="right")
    for row in rows:
        table.add_row(*row)
    return table


def _run(args: argparse.Namespace, console: Console) -> list[str]:
    check_outputs(args, ["plan"])
    settings = search_settings(args)
    model = model_from_args(args)
    scenario = scenario_from_args(args, model.robot)
    try:
        plan = plan_manoeuvre(model, scenario, max_acceleration=args.max_acceleration, settings=settings)
    except PlanSettingsError as exc:
        raise ScenarioError(exc.field, exc.message) from None
    follower = make_resolver("qp", QpParameters(sign_policy="plan", max_acceleration=plan.max_acceleration))
    result = simulate(model, plan.scenario, follower, plan=plan)  # the plan's run, every series
    reference = simulate(model, plan.scenario, make_resolver("pinv"))
    labels = ["pinv", "plan"]
    if args.markdown:
        console.print(markdown_table([reference, result], labels), markup=False, highlight=False, soft_wrap=True)
    else:
        console.print(summary_table([reference, result], labels, "plan of the whole manoeuvre (kinematic plant)"))
    passes = _passes_table(plan, args.markdown)
    console.print(passes, markup=False, highlight=False, soft_wrap=True) if args.markdown else console.print(passes)
    if args.json is not None:
        with _replaced_when_written(args.json) as partial:
            partial.write_text(json.dumps({**plan.to_dict(), "joint_names": list(model.joint_names)}, allow_nan=False))
        console.print(f"wrote {args.json}", markup=False, highlight=False)
    others = copy.copy(args)
    others.json = None
    _write_outputs(others, [result], ["plan"], console)
    return goal_misses([result], ["plan"])


def run_command(args: argparse.Namespace, console: Console | None = None) -> int:
    """Run a parsed ``plan`` command; returns the exit status (``stribeck simulate``'s)."""
    return simulation_cli.run_command(args, console, body=_run)


def register(subparsers) -> None:
    """Add the ``plan`` subcommand to an argparse subparsers object (``func=run_command``)."""
    plan = subparsers.add_parser(
        "plan", help="plan the null-space motion of a whole manoeuvre",
        description="Search the null-space motion of the whole manoeuvre, closed loop, for the least time below "
        "v_s with every joint's rate change within max_acceleration x control_period, the task met exactly, within "
        "the joint limits and within torque bounds relative to pinv (POST /v1/plan; docs/qp.md).",
    )
    search = plan.add_argument_group("search (POST /v1/plan's search block)")
    search.add_argument("--max-acceleration", type=float, default=0.05,
                        help="a_max, rad/s^2 (default 0.05): every joint's command changes by at most a_max h per step")
    search.add_argument("--beam-width", type=int, help="candidates kept per step (default 128, at most 512)")
    search.add_argument("--grid", type=int, help="children per candidate and step (default 5, 2..9)")
    search.add_argument("--passes", type=int, help="torque prices tried at most (default 5)")
    search.add_argument("--torque-ratio", type=float, help="torque bounds: peak and variation at most this x pinv's "
                        "(default 3)")
    search.add_argument("--no-torque-bounds", action="store_true", help="no torque bounds (one pass)")
    _add_scenario_options(plan)
    plan.set_defaults(func=run_command)
