"""What a sweep runs: grid points x random draws x variants, every run rebuilt from its index.

A sweep is the product of

* ``G`` grid points: base scenarios, one per combination of the listed values (the caller expands
  the grid; each point is a validated :class:`~solvers.simulation.Scenario`),
* ``D`` random draws (``D = 1`` without random draws), and
* ``V`` variants: resolvers with their parameters, each with a label,

in that nesting, so the run with index ``i`` is

    variant  v = i mod V,
    scenario s = i div V          (the paired unit: every variant runs the same scenario s),
    grid     g = s div D,   draw d = s mod D.

Draw ``d`` may set two things, each from generators seeded with ``(seed, d)`` alone (so a draw does
not depend on ``count``, on the grid point, or on which runs ran before):

* a reachable goal: joint-space offsets ``delta_j ~ U[-goal_offset, goal_offset]`` from ``q0``
  (generator ``(seed, d)``), mapped to the end-effector pose by forward kinematics with the base at
  its initial pose. That pose becomes the scenario's ``target_pose`` (in its orientation
  convention). The arm can hold that pose with a fixed base; free-floating, the base moves as the
  arm does (eq. 4), so the goal is reachable in most draws but not guaranteed: the final errors in
  the summary say whether it was reached.
* friction parameters (eq. 6), each in its own range ``[low, high]``, uniformly or log-uniformly,
  from a generator of its own, ``(seed, d, FRICTION_STREAM, crc32(name))``: a parameter's draw does
  not depend on which other parameters are drawn, nor on the goals (adding a range to a spec
  leaves the other draws as they were). The drawn values replace the grid point's.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import zlib
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from ..friction import FrictionParameterError, FrictionParameters
from ..model import FreeFloatingModel
from ..robot import RobotDescription
from ..simulation.scenario import Scenario


@dataclass(frozen=True)
class Variant:
    """One resolver of the comparison: ``label`` names it in the rows and statistics;
    ``parameters`` is the resolver's parameter dataclass (None: its defaults)."""

    label: str
    resolver: str
    parameters: Any = None


#: Friction parameters a sweep may draw: the numbers of :class:`~solvers.friction.FrictionParameters`.
RANDOM_FRICTION_PARAMETERS = tuple(f.name for f in dataclasses.fields(FrictionParameters) if f.name != "mode")
#: Entropy word that separates the friction generators from the goal generator (module docstring).
FRICTION_STREAM = 1
SCALES = ("linear", "log")


@dataclass(frozen=True)
class FrictionRange:
    """Friction parameter ``name`` drawn in ``[low, high]``: uniformly (``linear``) or
    log-uniformly (``log``: uniform in ln, for a parameter known to within orders of magnitude
    such as the bristle stiffness sigma0; needs ``low > 0``)."""

    name: str
    low: float
    high: float
    scale: Literal["linear", "log"] = "linear"

    def __post_init__(self) -> None:
        if self.name not in RANDOM_FRICTION_PARAMETERS:
            raise FrictionParameterError(self.name, f"not a friction parameter; one of {', '.join(RANDOM_FRICTION_PARAMETERS)}")
        if self.scale not in SCALES:
            raise FrictionParameterError(self.name, f"scale must be one of {', '.join(SCALES)}, got {self.scale!r}")
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise FrictionParameterError(self.name, f"range must be finite with low <= high, got [{self.low}, {self.high}]")
        if self.scale == "log" and self.low <= 0.0:
            raise FrictionParameterError(self.name, f"a log scale needs low > 0, got {self.low}")

    def value(self, u: float) -> float:
        """The parameter at quantile ``u`` in [0, 1) of its distribution (clipped into the range)."""
        if self.scale == "log":
            x = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            x = self.low + u * (self.high - self.low)
        return float(min(max(x, self.low), self.high))


@dataclass(frozen=True)
class RandomDraws:
    """``count`` seeded draws (module docstring): a reachable goal within ``goal_offset`` rad per
    joint of ``q0`` (None: the grid point's ``target_pose`` stays), and the ``friction`` ranges."""

    count: int
    seed: int = 0
    goal_offset: float | None = 0.3
    friction: tuple[FrictionRange, ...] = ()

    def __post_init__(self) -> None:
        names = [r.name for r in self.friction]
        if len(set(names)) != len(names):
            raise FrictionParameterError("friction", f"each parameter at most once, got {names}")

    def joint_offsets(self, draw: int, dof: int) -> np.ndarray:
        """The joint-space offset of draw ``draw`` (rad): a function of (seed, draw) only."""
        rng = np.random.default_rng((self.seed, draw))
        return rng.uniform(-self.goal_offset, self.goal_offset, dof)

    def friction_values(self, draw: int) -> dict[str, float]:
        """The friction parameters of draw ``draw``: each a function of (seed, draw, its name) only."""
        out = {}
        for r in self.friction:
            rng = np.random.default_rng((self.seed, draw, FRICTION_STREAM, zlib.crc32(r.name.encode())))
            out[r.name] = r.value(float(rng.random()))
        return out

    def check_friction(self, base: FrictionParameters) -> None:
        """Raise :class:`FrictionParameterError` unless every draw on ``base`` is valid.

        The friction's constraints are a range per parameter and T_s >= T_c: a box and a linear
        inequality, which hold on the whole box of ranges when they hold at its corners, so
        checking the 2^k corners proves every draw valid before any run."""
        ranges = self.friction
        for corner in itertools.product(*((r.low, r.high) for r in ranges)):
            values = {r.name: v for r, v in zip(ranges, corner)}
            try:
                dataclasses.replace(base, **values).check()
            except FrictionParameterError as exc:
                raise FrictionParameterError(exc.field, f"{exc.reason} (at the corner {values} of the ranges)") from None


@dataclass(frozen=True)
class Run:
    """Run ``index`` of a plan: what it varies and the scenario and variant it runs."""

    index: int
    scenario_index: int
    grid_index: int
    draw: int | None
    variant: Variant
    scenario: Scenario
    varied: dict[str, Any]


@dataclass(frozen=True)
class SweepPlan:
    """A sweep expanded into indexable runs (module docstring).

    Attributes:
        robot: the arm every run uses (each worker builds its model once).
        grid: base scenarios, one per grid point, in product order.
        grid_values: per grid point, the values the grid set (field -> value), for the rows.
        variants: the resolvers compared.
        random: the random draws, or None (one draw: the grid point as it is).
    """

    robot: RobotDescription
    grid: tuple[Scenario, ...]
    grid_values: tuple[dict[str, Any], ...]
    variants: tuple[Variant, ...]
    random: RandomDraws | None = None

    def __post_init__(self) -> None:
        if not self.grid or len(self.grid) != len(self.grid_values):
            raise ValueError("grid: one scenario and one dict of values per grid point, at least one")
        if not self.variants:
            raise ValueError("variants: at least one")
        if self.random is not None:
            if self.random.count < 1:
                raise ValueError("random.count: must be >= 1")
            for friction in {scenario.friction for scenario in self.grid}:
                self.random.check_friction(friction)

    @property
    def draws(self) -> int:
        return self.random.count if self.random is not None else 1

    @property
    def scenarios_total(self) -> int:
        """Paired units: grid points x draws."""
        return len(self.grid) * self.draws

    @property
    def runs_total(self) -> int:
        return self.scenarios_total * len(self.variants)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(v.label for v in self.variants)

    def control_steps(self) -> int:
        """Control steps of the whole sweep (each grid point's steps x draws x variants): the
        physics work a server bounds up front. Random draws do not change a run's length."""
        return sum(s.steps for s in self.grid) * self.draws * len(self.variants)

    def run(self, index: int, model: FreeFloatingModel) -> Run:
        """Run ``index`` (0 <= index < runs_total), rebuilt from the plan alone."""
        if not 0 <= index < self.runs_total:
            raise IndexError(f"run index {index} outside 0..{self.runs_total - 1}")
        scenario_index, v = divmod(index, len(self.variants))
        g, d = divmod(scenario_index, self.draws)
        scenario = self.grid[g]
        varied = dict(self.grid_values[g])
        if self.random is not None:
            changes: dict[str, Any] = {}
            if self.random.goal_offset is not None:
                offsets = self.random.joint_offsets(d, model.dof)
                changes["target_pose"] = reachable_pose(model, scenario, offsets)
                varied["goal_joint_offset"] = [float(x) for x in offsets]
            friction = self.random.friction_values(d)
            if friction:
                changes["friction"] = friction
                varied.update({f"friction.{name}": value for name, value in friction.items()})
            scenario = scenario.with_changes(**changes)
        return Run(index, scenario_index, g, d if self.random is not None else None, self.variants[v], scenario, varied)


def reachable_pose(model: FreeFloatingModel, scenario: Scenario, joint_offsets) -> tuple[float, ...]:
    """The end-effector pose at ``q0 + joint_offsets`` with the base at its initial pose, as a
    ``target_pose`` in the scenario's orientation convention (position m, inertial frame)."""
    q = np.asarray(scenario.q0, dtype=float) + np.asarray(joint_offsets, dtype=float)
    kin = model.kinematics(model.configuration(q, scenario.base_position, scenario.base_orientation))
    if scenario.orientation_convention == "rpy":
        orientation = pin.rpy.matrixToRpy(kin.ee_rotation)
    else:
        orientation = pin.log3(kin.ee_rotation)
    return tuple(float(x) for x in (*kin.ee_position, *orientation))
