"""What every answer of the qp says besides theta_dot: its notes and its details.

Shared by the null-space lanes (:mod:`.lanes`) and the general path (:mod:`.resolver`), so that
an answer reads the same whichever of them gave it.
"""

from __future__ import annotations

from ...parameters.notes import Note
from ...parameters.qp import QpDetails
from ..base import VelocityTask


def floor_slack_note(active: list[int]) -> Note:
    """The note of an answer whose floors took slack at ``active``."""
    return Note("floor_slack", f"floor slack active at joints {active}", tuple(active))


def slewing_note(active: list[int], following: str | None = None) -> Note:
    """The note of an interval-lane answer whose floors took slack at ``active``: moving between
    band-free intervals, or ``following`` a plan (what it follows, in words)."""
    doing = following or "moving between band-free intervals"
    return Note("following_plan" if following else "slewing", f"{doing}: floor slack at joints {active}", tuple(active))


def held_note(bounds, held: tuple[int, ...]) -> Note:
    """The note of an answer the joint limits (``bounds``, :class:`solvers.limits.VelocityBounds`)
    hold at a bound at joints ``held``."""
    return Note("joint_limit_bound", f"joint limits hold the answer at a bound: {bounds.describe(held)}", held)


def beyond_note(beyond: list[int]) -> Note:
    """The note of an answer whose floor side lies beyond the joint limits at ``beyond``."""
    return Note("floor_beyond_limits", f"Stribeck floor beyond the joint limits at joints {beyond}: the limits win "
                "(floor slack)", tuple(beyond))


def limit_notes(task: VelocityTask, held: tuple[int, ...], signs, floor: float, notes: list[Note]) -> tuple[int, ...]:
    """The joints the limits held at a bound (``held``), with notes saying so (appended to ``notes``).

    Where a joint's floor side lies beyond its limits (sigma_i = +1 and upper_i < floor, or
    sigma_i = -1 and lower_i > -floor) no answer can keep both: the limits win and the floor
    takes slack; the note names those joints too.
    """
    bounds = task.bounds
    if bounds is None:
        return ()
    if held:
        notes.append(held_note(bounds, held))
    beyond = [i for i, (sign, low, high) in enumerate(zip(signs, bounds.lower.tolist(), bounds.upper.tolist()))
              if (sign > 0 and high < floor) or (sign < 0 and low > -floor)]
    if beyond:
        notes.append(beyond_note(beyond))
    return held


def lane_details(lane: str, stage: str, slack, signs, objective: float, floor: float,
                 task_slack_norm: float = 0.0) -> QpDetails:
    """The details of an answer of the null-space lanes (closed form, interval, preview,
    relaxation): checked in the same pass, no backend iterations, no fallbacks."""
    return QpDetails(backend="nullspace", solver_status=lane, iterations=0, stage=stage, slack=slack, signs=signs,
                     objective=objective, floor=floor, task_slack_norm=task_slack_norm)
