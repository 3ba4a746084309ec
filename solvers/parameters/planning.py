"""What a plan of the whole manoeuvre searches (the planner: :mod:`solvers.planning`), and the caps
that bound its cost whatever the request.

The cost of a plan is its candidate evaluations: one kinematics, pseudo-inverse and torque
evaluation per candidate kept per control step and per pass (:mod:`solvers.planning.beam`),
30-90 us each here, plus ``grid`` children per candidate (vectorised). Each knob is capped, and so
is their product:

    beam_width x steps x passes <= MAX_EVALUATIONS   (steps = duration / control_period + 1),

so a request can ask for a few minutes of search at most on this machine (docs/qp.md has the
measurements). A cap exceeded is a :class:`PlanSettingsError` naming the field (``beam_width``,
``grid``, ``passes``, ``torque_ratio``, ``cell``; ``duration`` for the steps), which the service
answers as a 422. The wire's ``search`` block derives from :class:`SearchSettings`
(:func:`schemas.resolvers.wire_model`). This module imports only the standard library.
"""

from __future__ import annotations

from dataclasses import dataclass

from .fields import ParameterError, check, parameter

#: Widest beam: candidates kept per control step.
MAX_BEAM_WIDTH = 512
#: Most children per candidate and step: points across the step's window of null-space rates.
MAX_GRID = 9
#: Most control steps one plan may cover (duration / control_period + 1): 400 s at 0.1 s.
MAX_PLAN_STEPS = 4001
#: The torque prices tried, in order, in joint-samples per the pinv motion's own torque variation
#: (:mod:`solvers.planning.objective`); ``passes`` takes the first ones.
TORQUE_PRICES = (1.0, 3.0, 10.0, 30.0, 100.0)
#: Bisections of the torque price between the last pass over the bounds and the first within them,
#: when the latter spends more time below v_s (:func:`solvers.planning.plan_manoeuvre`).
REFINEMENTS = 3
#: Most candidate evaluations of one plan (beam_width x steps x passes, refinements included).
MAX_EVALUATIONS = 3_000_000


class PlanSettingsError(ParameterError):
    """A search setting (or the scenario's size) is out of bounds; ``field`` names it."""


@dataclass(frozen=True)
class SearchSettings:
    """What the planner searches (docs/qp.md, "Planning the whole manoeuvre")."""

    beam_width: int = parameter(128, "Candidates kept per control step.", ge=1, le=MAX_BEAM_WIDTH)
    grid: int = parameter(5, "Children per candidate and step: commanded null-space rates equally spaced across "
                          "the step's window (both ends included).", ge=2, le=MAX_GRID)
    passes: int = parameter(len(TORQUE_PRICES), "Torque prices tried at most, in rising order; the first plan "
                            "within the torque bounds is kept.", ge=1, le=len(TORQUE_PRICES))
    torque_ratio: float | None = parameter(
        3.0, "Torque bounds: peak |tau| and the sum of |delta tau| over the window each at most this times the "
        "plain pinv motion's (dimensionless); null: no bounds (one pass, torque only priced).", ge=1.0, le=1e6)
    cell: float = parameter(1.0, "Children whose commanded null-space rate falls in the same cell of this width, "
                            "in units of max_acceleration x control_period, are merged (the best kept); 0: no "
                            "merging (then the beam is an exhaustive search when it is wide enough).", ge=0.0,
                            le=100.0, wire=False)

    def __post_init__(self) -> None:
        try:
            check(self)
        except ParameterError as exc:
            raise PlanSettingsError(exc.field, exc.message) from None

    @property
    def prices(self) -> tuple[float, ...]:
        """The torque prices of the ladder, in order (one when there are no torque bounds)."""
        return TORQUE_PRICES[:1] if self.torque_ratio is None else TORQUE_PRICES[:self.passes]

    @property
    def finer_grid(self) -> int | None:
        """The grid of the planner's last pass (``grid + 2``, at most MAX_GRID; None at MAX_GRID)."""
        return None if self.grid >= MAX_GRID else min(self.grid + 2, MAX_GRID)

    @property
    def most_passes(self) -> int:
        """Passes a plan may take: the ladder's, the refinements when there are bounds, and the
        finer grid's."""
        refinements = 0 if self.torque_ratio is None or self.passes < 2 else REFINEMENTS
        return len(self.prices) + refinements + (self.finer_grid is not None)

    def check_size(self, steps: int) -> None:
        """:class:`PlanSettingsError` when a plan of ``steps`` control steps (samples) would exceed
        :data:`MAX_PLAN_STEPS` (named ``duration``) or :data:`MAX_EVALUATIONS` (named ``beam_width``)."""
        if steps > MAX_PLAN_STEPS:
            raise PlanSettingsError("duration", f"duration / control_period + 1 = {steps} steps exceeds the "
                                    f"planner's limit of {MAX_PLAN_STEPS}")
        work = self.beam_width * steps * self.most_passes
        if work > MAX_EVALUATIONS:
            raise PlanSettingsError("beam_width", f"beam_width x steps x passes = {self.beam_width} x {steps} x "
                                    f"{self.most_passes} = {work} candidate evaluations exceeds the planner's limit "
                                    f"of {MAX_EVALUATIONS}")
