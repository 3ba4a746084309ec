"""Sweeps on the wire: the spec (the same JSON for ``POST /v1/sweeps`` and ``stribeck sweep``),
a sweep's status with its paired statistics, and one row per (scenario, variant).

Runs are the product grid points x random draws x variants (``solvers.sweep.plan``). A grid field
lists values for one scenario field, validated exactly as that field is in ``/v1/simulate``;
friction parameters are named ``friction.NAME`` (``"friction.coulomb": [0.5, 1.0]``). Random draws
set a reachable goal and/or friction parameters within ranges
(``"random": {"count": 50, "friction": {"coulomb": {"low": 0.5, "high": 1.5}}}``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, create_model, model_validator

from .common import WireModel
from .jobs import JobState
from .simulation import MAX_COMPARE, CompareEntry, FrictionOverrides, ScenarioOverrides

#: Most values one grid field may list (the run count has its own server limit).
MAX_GRID_VALUES = 1000
#: Scenario fields a grid cannot vary: every run of a sweep uses one robot model.
NOT_GRIDDED = ("robot", "friction")


def _values_of(field, alias: str | None = None) -> Any:
    """``list[T]`` of a scenario field's own type and constraints, for its grid entry."""
    item = Annotated[(field.annotation, *field.metadata)] if field.metadata else field.annotation
    return (list[item] | None, Field(None, alias=alias, min_length=1, max_length=MAX_GRID_VALUES,
                                     description=f"Values of: {field.description or 'this scenario field'}"))


_GRID_FIELDS = {name: _values_of(f) for name, f in ScenarioOverrides.model_fields.items() if name not in NOT_GRIDDED}
_GRID_FIELDS.update({f"friction_{name}": _values_of(f, alias=f"friction.{name}")
                     for name, f in FrictionOverrides.model_fields.items()})

class _GridModel(WireModel):
    # Friction parameters go by their wire names only ("friction.coulomb"), not the attribute
    # names that hold them: an unlisted key is an error, as everywhere on the wire. They are written
    # by those names too, so a stored spec validates again (a server re-reads it to resume a sweep
    # and to draw its plots).
    model_config = ConfigDict(populate_by_name=False, validate_by_name=False, validate_by_alias=True,
                              serialize_by_alias=True)


SweepGrid = create_model(
    "SweepGrid",
    __base__=_GridModel,
    __doc__="Listed values per scenario field; the grid is their product (omitted fields keep the base scenario's).",
    **_GRID_FIELDS,
)


class _FrictionRangeBase(WireModel):
    scale: Literal["linear", "log"] = Field(
        "linear", description="'linear': uniform in [low, high]; 'log': uniform in ln (needs low > 0).")

    @model_validator(mode="after")
    def _ordered(self):
        if self.low > self.high:
            raise ValueError(f"low: must be <= high, got [{self.low}, {self.high}]")
        if self.scale == "log" and self.low <= 0.0:
            raise ValueError(f"low: a log scale needs low > 0, got {self.low}")
        return self


def _range_of(name: str, field) -> Any:
    """A ``{low, high, scale}`` model whose ends carry the friction field's own constraints."""
    end = Annotated[(float, *field.metadata)] if field.metadata else float
    model = create_model(
        f"SweepFrictionRange_{name}",
        __base__=_FrictionRangeBase,
        __doc__=f"Range of friction.{name} ({field.description})",
        low=(end, Field(description="Smallest value.")),
        high=(end, Field(description="Largest value.")),
    )
    return (model | None, Field(None, description=f"Draw friction.{name} in this range: {field.description}"))


SweepFrictionRanges = create_model(
    "SweepFrictionRanges",
    __base__=WireModel,
    __doc__="Friction parameters (eq. 6) drawn per random draw, each in its range; the others keep the scenario's.",
    **{name: _range_of(name, f) for name, f in FrictionOverrides.model_fields.items() if name != "mode"},
)


class SweepRandom(WireModel):
    """Seeded random draws: per draw, a reachable goal (joint offsets ~ U[-goal_offset, goal_offset]
    rad from q0, mapped to target_pose by forward kinematics, base at its initial pose) and the
    friction parameters listed in ``friction``, each within its range."""

    count: int = Field(ge=1, le=1_000_000, description="Number of random draws (paired scenarios per grid point).")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="Seed; draw d depends on (seed, d) only.")
    goal_offset: float | None = Field(
        0.3, gt=0.0, le=3.1416, allow_inf_nan=False,
        description="Largest joint-space offset of a goal from q0, rad; null: no random goals (target_pose stays).")
    friction: SweepFrictionRanges | None = Field(
        None, description="Friction parameters to draw, as {NAME: {low, high, scale}}; a parameter's draw depends "
                          "on (seed, d, NAME) only.")

    def friction_ranges(self) -> dict[str, dict[str, Any]]:
        """{friction parameter: {low, high, scale}} of the parameters drawn."""
        return self.friction.model_dump(exclude_none=True) if self.friction is not None else {}


class SweepSpec(WireModel):
    """A sweep: variants x (grid x random draws) over a base scenario."""

    variants: list[CompareEntry] = Field(
        min_length=1, max_length=MAX_COMPARE,
        description="Resolvers to compare (as in /v1/compare); labels must be unique (default: the resolver name).",
    )
    scenario: ScenarioOverrides = Field(default_factory=ScenarioOverrides, description="The base scenario.")
    grid: SweepGrid | None = Field(None, description="Listed values per scenario field (product over fields).")
    random: SweepRandom | None = Field(None, description="Random reachable goals (replace target_pose).")
    engine: Literal["local", "ray"] = Field("local", description="'local': a process pool here; 'ray': Ray tasks "
                                            "(needs the ray extra; RAY_ADDRESS names an existing cluster).")

    @model_validator(mode="after")
    def _unique_labels(self):
        labels = [entry.label or entry.resolver for entry in self.variants]
        duplicated = sorted({label for label in labels if labels.count(label) > 1})
        if duplicated:
            raise ValueError(f"variants: labels must be unique, {', '.join(duplicated)} repeats; give each variant a label")
        return self

    def labels(self) -> list[str]:
        return [entry.label or entry.resolver for entry in self.variants]

    def grid_items(self) -> dict[str, list[Any]]:
        """The grid as {wire field name: values} (friction parameters as ``friction.NAME``)."""
        if self.grid is None:
            return {}
        return self.grid.model_dump(by_alias=True, exclude_none=True)


SweepState = JobState


class SweepStatistic(WireModel):
    metric: str
    a: str = Field(description="Label of the reference variant.")
    b: str = Field(description="Label of the variant compared with it: differences are b - a.")
    n: int = Field(description="Paired scenarios (both variants finished).")
    mean_difference: float | None
    median_difference: float | None
    ci95: list[float] | None = Field(description="Bootstrap 95 % interval of the mean difference [lo, hi].")
    win_rate: float | None = Field(description="Share of scenarios where b is lower (better) than a; ties count half.")
    wins: int
    ties: int


class SweepLinks(WireModel):
    self: str
    rows: str
    rows_csv: str
    rows_parquet: str
    plots: dict[str, str] = Field(default_factory=dict, description="metric -> PNG, once done.")


class SweepStatus(WireModel):
    id: str
    state: SweepState
    engine: str
    runs_done: int
    runs_total: int
    eta_seconds: float | None = Field(None, description="Estimated seconds to go while running.")
    created: float = Field(description="Unix time, s.")
    started: float | None = None
    finished: float | None = None
    error: str | None = None
    statistics: list[SweepStatistic] | None = Field(None, description="Once done (or cancelled: over the finished runs).")
    links: SweepLinks


class SweepRow(WireModel):
    run_index: int
    scenario_index: int = Field(description="The paired unit: every variant runs scenario s.")
    label: str
    resolver: str
    varied: dict[str, Any] = Field(description="The grid values and random goal offsets of this run.")
    scenario: dict[str, Any] = Field(description="The full scenario that ran, as /v1/simulate takes it.")
    summary: dict[str, Any] | None = Field(description="The simulator's summary metrics; null when the run failed.")
    error: str | None = None


__all__ = ["SweepFrictionRanges", "SweepGrid", "SweepRandom", "SweepRow", "SweepSpec", "SweepStatistic", "SweepStatus"]
