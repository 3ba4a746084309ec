"""What a plan searches, and the caps that bound its cost whatever the request.

The cost of a plan is its candidate evaluations: one kinematics, pseudo-inverse and torque
evaluation per candidate kept per control step and per pass (:mod:`.beam`), about 30 us each here,
plus ``grid`` children per candidate (vectorised). Each knob is capped, and so is their product:

    beam_width x steps x passes <= MAX_EVALUATIONS   (steps = duration / control_period + 1),

so a request can ask for at most about a minute and a half of search on this machine
(docs/qp.md has the measurements). A cap exceeded is a :class:`PlanSettingsError` naming the
field (``beam_width``, ``grid``, ``passes``, ``torque_ratio``, ``cell``; ``duration`` for the
steps), which the service answers as a 422.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..friction import FieldValueError

#: Widest beam: candidates kept per control step.
MAX_BEAM_WIDTH = 512
#: Most children per candidate and step: points across the step's window of null-space rates.
MAX_GRID = 9
#: Most control steps one plan may cover (duration / control_period + 1): 400 s at 0.1 s.
MAX_PLAN_STEPS = 4001
#: The torque prices tried, in order, in joint-samples per the pinv motion's own torque variation
#: (:mod:`.objective`); ``passes`` takes the first ones.
TORQUE_PRICES = (1.0, 3.0, 10.0, 30.0, 100.0)
#: Bisections of the torque price between the last pass over the bounds and the first within them,
#: when the latter spends more time below v_s (:func:`.planner.plan_manoeuvre`).
REFINEMENTS = 3
#: Most candidate evaluations of one plan (beam_width x steps x passes, refinements included).
MAX_EVALUATIONS = 3_000_000


class PlanSettingsError(FieldValueError):
    """A search setting (or the scenario's size) is out of bounds; ``field`` names it."""


@dataclass(frozen=True)
class SearchSettings:
    """The search's own knobs (:mod:`.beam`, :mod:`.planner`).

    Attributes:
        beam_width: candidates kept per control step (1 .. MAX_BEAM_WIDTH).
        grid: children per candidate and step (2 .. MAX_GRID): equally spaced null-space rates
            across the step's window, its two ends included.
        passes: torque prices of the ladder at most (1 .. len(TORQUE_PRICES)); the ladder stops
            at the first plan within the torque bounds (then up to REFINEMENTS bisections).
        torque_ratio: the torque bounds, relative to the plain pinv motion of the same scenario:
            peak |tau| and the sum of |delta tau| over the window each at most this times pinv's
            (>= 1); None: no bounds (one pass, torque only priced).
        cell: children whose commanded null-space rate falls in the same cell of this width, in
            units of max_acceleration x control_period, are merged (the best kept); 0: no merging
            (then the beam is an exhaustive search when it is wide enough).
    """

    beam_width: int = 128
    grid: int = 5
    passes: int = len(TORQUE_PRICES)
    torque_ratio: float | None = 3.0
    cell: float = 1.0

    def __post_init__(self):
        _integer("beam_width", self.beam_width, 1, MAX_BEAM_WIDTH)
        _integer("grid", self.grid, 2, MAX_GRID)
        _integer("passes", self.passes, 1, len(TORQUE_PRICES))
        if self.torque_ratio is not None and not (_finite(self.torque_ratio) and self.torque_ratio >= 1.0):
            raise PlanSettingsError("torque_ratio", f"must be a finite number >= 1 or null, got {self.torque_ratio!r}")
        if not (_finite(self.cell) and 0.0 <= self.cell <= 100.0):
            raise PlanSettingsError("cell", f"must be in [0, 100], got {self.cell!r}")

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


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integer(name: str, value, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise PlanSettingsError(name, f"must be an integer in [{low}, {high}], got {value!r}")
