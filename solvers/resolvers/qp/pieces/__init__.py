"""The pieces of the slack QP, one concept per module, each contributing its blocks.

Like Pink's tasks and limits: a piece is a small object whose ``contribute(qp)`` adds its cost
terms, rows or bounds to a :class:`~..standard_form.StandardQp`. The numbers of every constraint
come from the problem's :class:`~..constraints.QpConstraints` (the one description the lanes read
too); a new per-joint velocity bound goes there (:data:`..constraints.VELOCITY_BOUNDS`) and
reaches these backends through :class:`JointLimitBounds`, the box.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from ..standard_form import Stage, StandardQp
from .continuity import ContinuityTerm
from .floor import StribeckFloor
from .joint_limits import JointLimitBounds
from .slew import SlewWindow
from .task import TaskEquality
from .tracking import ReferenceTracking

if TYPE_CHECKING:  # the problem builds its standard forms from the pieces
    from ..problem import SlackQp


class Piece(Protocol):
    def contribute(self, qp: StandardQp) -> None: ...


def pieces_for(problem: SlackQp, stage: Stage) -> list[Piece]:
    """Every piece of ``problem`` (the stage is read from the StandardQp's layout)."""
    p = problem.parameters
    pieces: list[Piece] = [
        ReferenceTracking(problem.reference),
        ContinuityTerm(problem.current, p.continuity_weight),
        TaskEquality(problem.jacobian, problem.target, p.advanced.task_slack_weight),
        StribeckFloor(problem.signs, problem.floor, p.advanced.slack_linear_weight, p.advanced.slack_quadratic_weight),
    ]
    if problem.joint_lower is not None:
        pieces.append(JointLimitBounds(problem.joint_lower, problem.joint_upper))
    window = problem.slew_window()
    if window is not None:
        scaled = (window[0] / problem.scale, window[1] / problem.scale)
        pieces.append(SlewWindow(problem.task.pinv.null_vector, problem.reference, scaled))
    return pieces


__all__ = ["ContinuityTerm", "JointLimitBounds", "Piece", "ReferenceTracking", "SlewWindow", "StribeckFloor", "TaskEquality",
           "pieces_for"]
