"""What the slack QP did, in ``Resolution.details``: the one typed record of every answer path."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(slots=True)
class QpFallback:
    """A backend whose answer was rejected, and why (solver status, failed verification, time)."""

    backend: str
    reason: str


@dataclass(slots=True)
class QpDetails:
    """The QP's answer record (docs/qp.md lists how to read it).

    Attributes:
        backend: backend that produced the answer (after any fallback); ``pinv`` when every
            backend failed.
        solver_status: the backend's own status string.
        iterations: backend iterations (0 for the closed forms).
        stage: which problem answered: ``hard`` floors, floors with ``slack``, task ``relaxed``, or ``pinv``.
        slack: floor slack per joint, rad/s (0: floor met).
        signs: direction chosen per joint for the floor, -1 or +1.
        objective: objective value at the solution (scaled units).
        fallbacks: backends tried and rejected before the answer, in order.
        verified: the returned theta_dot was checked against the constraints.
        floor: floor |theta_dot_i| >= v_s (1 + margin) in force, rad/s.
        task_slack_norm: ||J* theta_dot - x_dot|| allowed by a relaxed task (0: exact).
    """

    backend: str
    solver_status: str
    iterations: int
    stage: str
    slack: list[float]
    signs: list[int]
    objective: float
    fallbacks: list[QpFallback] = field(default_factory=list)
    verified: bool = True
    floor: float = 0.0
    task_slack_norm: float = 0.0
