"""What a sweep runs: grid points x random goals x variants, every run rebuilt from its index.

A sweep is the product of

* ``G`` grid points: base scenarios, one per combination of the listed values (the caller expands
  the grid; each point is a validated :class:`~solvers.simulation.Scenario`),
* ``D`` random draws (``D = 1`` without random goals), and
* ``V`` variants: resolvers with their parameters, each with a label,

in that nesting, so the run with index ``i`` is

    variant  v = i mod V,
    scenario s = i div V          (the paired unit: every variant runs the same scenario s),
    grid     g = s div D,   draw d = s mod D.

Draw ``d`` is a reachable goal: joint-space offsets ``delta_j ~ U[-goal_offset, goal_offset]`` from
``q0``, drawn from a generator seeded with ``(seed, d)`` alone (so a draw does not depend on
``count``, on the grid point, or on which runs ran before), mapped to the end-effector pose by
forward kinematics with the base at its initial pose. That pose becomes the scenario's
``target_pose`` (in its orientation convention). The arm can hold that pose with a fixed base;
free-floating, the base moves as the arm does (eq. 4), so the goal is reachable in most draws but
not guaranteed: the final errors in the summary say whether it was reached.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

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


@dataclass(frozen=True)
class RandomGoals:
    """``count`` seeded draws of reachable goals within ``goal_offset`` rad per joint of ``q0``."""

    count: int
    seed: int = 0
    goal_offset: float = 0.3

    def joint_offsets(self, draw: int, dof: int) -> np.ndarray:
        """The joint-space offset of draw ``draw`` (rad): a function of (seed, draw) only."""
        rng = np.random.default_rng((self.seed, draw))
        return rng.uniform(-self.goal_offset, self.goal_offset, dof)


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
        random: the random goals, or None (one draw: the grid point's own target pose).
    """

    robot: RobotDescription
    grid: tuple[Scenario, ...]
    grid_values: tuple[dict[str, Any], ...]
    variants: tuple[Variant, ...]
    random: RandomGoals | None = None

    def __post_init__(self) -> None:
        if not self.grid or len(self.grid) != len(self.grid_values):
            raise ValueError("grid: one scenario and one dict of values per grid point, at least one")
        if not self.variants:
            raise ValueError("variants: at least one")
        if self.random is not None and self.random.count < 1:
            raise ValueError("random.count: must be >= 1")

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
        physics work a server bounds up front. Random goals do not change a run's length."""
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
            offsets = self.random.joint_offsets(d, model.dof)
            scenario = scenario.with_changes(target_pose=reachable_pose(model, scenario, offsets))
            varied["goal_joint_offset"] = [float(x) for x in offsets]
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
