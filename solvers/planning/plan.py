"""A plan of the whole manoeuvre, and what was searched to make it.

The plan's series are the simulator's own run of the scenario on the kinematic plant following
the planned answers (:mod:`.planner`), so its commands, joint angles and summary are those
``/v1/simulate`` reports for ``"qp": {"sign_policy": "plan"}`` on that plant. ``answers`` (the
planned u_k) is what a follower replays on any plant (:mod:`.follower`).

Frames and units: joint quantities in rad and rad/s per joint (the robot's joint order); times
in s; torques in N m.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..simulation.scenario import Scenario
from .follower import PlanFollower


@dataclass(frozen=True)
class PassReport:
    """One pass of the search (:mod:`.beam`) and the simulator's run of its plan.

    Attributes:
        price: c, joint-samples per the pinv motion's torque variation (:mod:`.objective`).
        grid: the children per candidate and step this pass searched.
        objective: J of the pass's best candidate.
        band: its joint-samples below v_s, as the search counted them.
        low_speed_fraction, peak_tau, torque_variation: the run's (the simulator's summary:
            share below v_s, max |tau| N m, sum of |delta tau| N m, over the window).
        within_bounds: peak and variation within the torque bounds (True when there are none).
        slew_violations: steps of the run (all of them, ramps included) at which some joint's
            command changed by more than a_max h: 0 unless the search met states where no
            command keeps the slew bound within the joint limits (the limits win there).
        evaluations: candidate evaluations (kinematics, pseudo-inverse, torques).
        wall_time_s: the pass and its run, s.
    """

    price: float
    grid: int
    objective: float
    band: float
    low_speed_fraction: float
    peak_tau: float
    torque_variation: float
    within_bounds: bool
    slew_violations: int
    evaluations: int
    wall_time_s: float


@dataclass(frozen=True)
class SearchReport:
    """What was searched: the beam's width, grid and merging cell, the pinv reference and the
    torque bounds derived from it (N m; None without bounds), every pass, which one was kept,
    and the wall time of the whole plan, s."""

    beam_width: int
    grid: int
    cell: float
    torque_ratio: float | None
    reference: dict[str, float]
    bounds: dict[str, float] | None
    passes: list[PassReport]
    chosen: int
    wall_time_s: float


@dataclass(frozen=True)
class Plan:
    """A plan of ``scenario`` (kinematic plant) for ``robot``.

    Attributes:
        robot: the robot's name.
        scenario: the scenario planned (every field, SI).
        max_acceleration: a_max, rad/s^2, every step's bound.
        window_blend: the window's ramps, s.
        t: sample times (N+1,), s.
        answers: the planned answers u_k (N+1, n), rad/s; NaN where the window weight is 0.
        commands: the commands theta_dot_k (N+1, n), rad/s.
        q: the joint angles (N+1, n), rad.
        window_weight: w_k (N+1,).
        summary: the simulator's summary of the run (:func:`solvers.simulation.metrics.summarize`).
        search: the :class:`SearchReport`.
    """

    robot: str
    scenario: Scenario
    max_acceleration: float
    window_blend: float
    t: np.ndarray
    answers: np.ndarray
    commands: np.ndarray
    q: np.ndarray
    window_weight: np.ndarray
    summary: dict[str, Any]
    search: SearchReport = field(repr=False)

    def follower(self) -> PlanFollower:
        """A fresh follower of this plan (one per run or session)."""
        return PlanFollower(self.answers)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able, the layout of the wire's plan (``series`` holds the per-sample arrays, NaN
        answers as None)."""
        return {
            "robot": self.robot,
            "scenario": self.scenario.to_dict(),
            "max_acceleration": self.max_acceleration,
            "window_blend": self.window_blend,
            "series": {
                "t": self.t.tolist(),
                "dq_cmd": self.commands.tolist(),
                "q": self.q.tolist(),
                "answers": [None if not np.all(np.isfinite(row)) else row.tolist() for row in self.answers],
                "window_weight": self.window_weight.tolist(),
            },
            "summary": self.summary,
            "search": asdict(self.search),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Plan:
        """Inverse of :meth:`to_dict` (extra keys, such as the wire's ``plan_id``, are ignored)."""
        series = data["series"]
        n = len(series["dq_cmd"][0])
        answers = np.array([[np.nan] * n if row is None else row for row in series["answers"]], dtype=float)
        search = dict(data["search"])
        search["passes"] = [PassReport(**entry) for entry in search["passes"]]
        return cls(data["robot"], Scenario.from_dict(data["scenario"]), float(data["max_acceleration"]),
                   float(data["window_blend"]), np.array(series["t"], dtype=float), answers,
                   np.array(series["dq_cmd"], dtype=float), np.array(series["q"], dtype=float),
                   np.array(series["window_weight"], dtype=float), data["summary"], SearchReport(**search))
