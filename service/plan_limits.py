"""The server's bound on planning work: /v1/plan and every run that plans first.

A plan costs about one candidate evaluation (kinematics, pseudo-inverse, torques; 30-90 us here) per
beam member, control step and pass (:mod:`solvers.parameters.planning`). The planner caps that at
3e6 itself; a server may cap it lower (``max_plan_evaluations``), for /v1/plan requests and for
the plan a simulate, compare or sweep run with the qp's ``plan`` sign policy makes first (with the
planner's default search), each refused with a 422 naming the field before any work.
"""

from __future__ import annotations

from solvers.planning import SearchSettings, follows_plans

from .problems import ServiceError


def check_plan_work(server, scenario, settings: SearchSettings, field: str) -> None:
    """422 naming ``field`` when a plan of ``scenario`` with ``settings`` would take more candidate
    evaluations than the server's ``max_plan_evaluations``."""
    work = settings.beam_width * (scenario.steps + 1) * settings.most_passes
    if work > server.max_plan_evaluations:
        raise ServiceError(422, f"planning {scenario.steps + 1} steps with a beam of {settings.beam_width} over "
                           f"{settings.most_passes} passes is {work} candidate evaluations, above this server's limit "
                           f"of {server.max_plan_evaluations} (max_plan_evaluations)", field=field,
                           code="plan_too_large")


def check_followers(server, scenario, resolvers, prefixes) -> None:
    """:func:`check_plan_work` for each resolver that plans first (default search), naming
    ``<prefix>duration``."""
    for resolver, prefix in zip(resolvers, prefixes):
        if follows_plans(resolver):
            check_plan_work(server, scenario, SearchSettings(), f"{prefix}duration")
