"""Following a plan step by step: the history object a stepper hands the qp's ``plan`` policy.

A :class:`PlanFollower` is made per run (or per streaming session) from a plan's answers u_k
(rad/s, one row per control step; NaN where the plan's window weight is 0). The stepper tells it,
before each step, which step k it is, at which window weight w the command will be blended and
what the previous command was (:meth:`PlanFollower.begin`); the qp's plan lane then asks
:meth:`PlanFollower.target` for (u_k, w, previous command) and projects u_k on the line of the
measured state
(:func:`solvers.resolvers.qp.planned.planned_choice`). Past the plan's last step, or at a step the
plan has no answer for, there is no target and the lane answers as ``interval``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class PlanFollower:
    """One sequence of steps along a plan's answers (module docstring).

    Attributes:
        answers: u_k (N+1, n), rad/s; NaN rows where the plan has none.
        step: the step being answered (None before the first).
        weight: its window weight.
    """

    __slots__ = ("answers", "step", "weight", "previous")

    def __init__(self, answers: np.ndarray):
        self.answers = np.asarray(answers, dtype=float)
        self.step: int | None = None
        self.weight = 0.0
        self.previous: np.ndarray | None = None

    def begin(self, step: int, window_weight: float, previous_command: np.ndarray) -> None:
        """Step ``step`` (0-based) is answered next, its command blended at ``window_weight``;
        ``previous_command`` is the sequence's last command (rad/s; zeros before the first)."""
        self.step, self.weight, self.previous = int(step), float(window_weight), previous_command

    def observe(self, normal, particular, period: float) -> None:
        """Every task of the sequence passes here (the qp resolver's history hook); a plan needs
        none of them: its answers are fixed."""

    def target(self) -> tuple[np.ndarray, float, np.ndarray] | None:
        """(u_k, w, previous command) for the step being answered, or None when the plan has no
        answer for it."""
        step = self.step
        if step is None or step >= self.answers.shape[0] or self.weight <= 0.0:
            return None
        answer = self.answers[step]
        return None if not np.all(np.isfinite(answer)) else (answer, self.weight, self.previous)


@dataclass(frozen=True)
class PlannedPath:
    """Planned answers u (N+1, n) not yet rolled out into a :class:`~.plan.Plan`: what a run
    follows while the planner checks a pass (``simulate(..., plan=...)`` takes either)."""

    answers: np.ndarray

    def follower(self) -> PlanFollower:
        return PlanFollower(self.answers)
