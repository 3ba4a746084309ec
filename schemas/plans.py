"""Plans on the wire: ``POST /v1/plan`` (and ``/v1/plan/jobs``), ``GET /v1/plan/{plan_id}``.

A plan request is a simulate request's scenario fields (:class:`schemas.simulation.ScenarioOverrides`,
``window_blend`` among them: the ramps the plan is blended in and out with, the qp's 2 s by
default) plus the bound the null-space motion is planned under (the qp's ``max_acceleration``) and
the search's own knobs (``search``: the wire model of
:class:`solvers.parameters.planning.SearchSettings`, its bounds and words; a 422 naming the field
beyond them; the planner bounds their product and the run's length, answered as a 422 naming
``search.beam_width`` or ``duration``).
"""

from __future__ import annotations

from typing import Any

from pydantic import Field

from solvers.parameters.planning import SearchSettings

from .common import WireModel
from .resolvers import wire_model
from .simulation import ScenarioOverrides

#: The ``search`` block, derived from the planner's one definition of its knobs.
PlanSearch = wire_model(SearchSettings)


class PlanRequest(ScenarioOverrides):
    """The scenario to plan (every field optional: the paper's manoeuvre) and how."""

    max_acceleration: float = Field(
        0.05, gt=0.0, le=1e6, allow_inf_nan=False,
        description="a_max, rad/s^2: every joint's command changes by at most a_max x control_period per step, the "
        "window's ramps included (the qp's max_acceleration).",
    )
    search: PlanSearch | None = Field(None, description="The search's knobs; missing: their defaults.")


class PlanSeries(WireModel):
    """One row per control sample (never decimated: a follower needs every step)."""

    t: list[float] = Field(description="Sample times, s.")
    dq_cmd: list[list[float]] = Field(description="The commands, rad/s per joint (the simulator's run of the plan, "
                                      "kinematic plant).")
    q: list[list[float]] = Field(description="The joint angles, rad.")
    answers: list[list[float] | None] = Field(
        description="The planned answers u_k, rad/s per joint, that a follower projects on the measured state's "
        "line (null where the window weight is 0: pinv there).")
    window_weight: list[float] = Field(description="The window weight of each sample, in [0, 1].")


class PlanPass(WireModel):
    price: float = Field(description="Torque price: joint-samples per the pinv motion's torque variation.")
    grid: int = Field(description="Children per candidate and step this pass searched (the last pass: grid + 2).")
    objective: float = Field(description="The pass's objective (docs/qp.md).")
    band: float = Field(description="Joint-samples below v_s in the window, as the search counted them.")
    low_speed_fraction: float = Field(description="The simulator's share below v_s of the pass's plan.")
    peak_tau: float = Field(description="Its peak |tau| over the window, N m.")
    torque_variation: float = Field(description="Its sum of |delta tau| over the window, N m.")
    within_bounds: bool = Field(description="Peak and variation within the torque bounds.")
    slew_violations: int = Field(description="Steps (ramps included) at which some joint's command changed by more "
                                 "than max_acceleration x control_period: 0 unless the search met states where no "
                                 "command keeps that bound within the joint limits (the limits win there).")
    evaluations: int = Field(description="Candidate evaluations (kinematics, pseudo-inverse, torques).")
    wall_time_s: float = Field(description="The pass and its run, s.")


class PlanSearchReport(WireModel):
    """What was searched."""

    beam_width: int
    grid: int
    cell: float = Field(description="Merging cell, in units of max_acceleration x control_period (0: none).")
    torque_ratio: float | None
    reference: dict[str, float] = Field(description="The plain pinv motion: low_speed_fraction, peak_tau (N m), "
                                        "torque_variation (N m).")
    bounds: dict[str, float] | None = Field(description="peak_tau and torque_variation bounds, N m (null: none).")
    passes: list[PlanPass]
    chosen: int = Field(description="Index of the pass kept.")
    wall_time_s: float = Field(description="The whole plan, s.")


class PlanResponse(WireModel):
    plan_id: str = Field(description="The plan's id: GET /v1/plan/{plan_id}, and a stream's opening 'plan'.")
    robot: str
    joint_names: list[str]
    scenario: dict[str, Any] = Field(description="The scenario planned (every field, SI; plant kinematic).")
    max_acceleration: float = Field(description="rad/s^2.")
    window_blend: float = Field(description="The window's ramps the plan was made with, s.")
    series: PlanSeries
    summary: dict[str, Any] = Field(description="The simulator's metrics of the plan's run (as /v1/simulate's).")
    search: PlanSearchReport


__all__ = ["PlanRequest", "PlanResponse", "PlanSearch"]
