"""Joint limits on the wire: what a robot has (GET /v1/robots/{name}) and what a request may tighten.

Per-joint lists in SI units: rad, rad/s, rad/s^2, N m. In a robot's ``limits`` a whole list is null
when the robot has no limit of that kind, an entry is null where that joint has none (e.g. a
joint without position limits). A request's ``limits`` block has the same fields: each list it
gives replaces the robot's for this request and must be at least as tight, joint by joint (a
looser value is a 422 naming the field).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from . import catalog
from .common import WireModel, bounded

#: Default control period, s: the paper's sampling period (the same value as
#: ``solvers.limits.DEFAULT_CONTROL_PERIOD``; wire models state it as a literal, a test checks they agree).
DEFAULT_CONTROL_PERIOD = 0.1
#: Default position-limit gain (the same value as ``solvers.limits.DEFAULT_POSITION_GAIN``, checked by a test).
DEFAULT_POSITION_GAIN = 0.5
#: Shortest control period, s (``solvers.limits.MIN_CONTROL_PERIOD``, checked by a test).
MIN_CONTROL_PERIOD = 1e-5

#: |limit| bound on the wire, in each kind's unit (far beyond any real arm's).
LIMIT_VALUE_BOUND = 1e6

LimitList = Annotated[list[bounded(LIMIT_VALUE_BOUND)], Field(min_length=1, max_length=catalog.MAX_DOF)]


class JointLimitsOut(WireModel):
    """A robot's joint limits (null: none of that kind; a null entry: none on that joint)."""

    position_lower: list[float | None] | None = Field(description="Lower position limits q_min, rad.")
    position_upper: list[float | None] | None = Field(description="Upper position limits q_max, rad.")
    velocity: list[float | None] | None = Field(description="Joint speed limits |theta_dot_i| <= v_max,i, rad/s.")
    acceleration: list[float | None] | None = Field(
        description="Joint acceleration limits, rad/s^2 (carried; the resolvers do not enforce them)."
    )
    torque: list[float | None] | None = Field(
        description="Joint torque limits, N m (carried; the resolvers do not enforce them)."
    )


class LimitOverrides(WireModel):
    """Tighter limits for this request, per joint (omitted or null: the robot's own)."""

    position_lower: LimitList | None = Field(None, description="q_min per joint, rad; each >= the robot's.")
    position_upper: LimitList | None = Field(None, description="q_max per joint, rad; each <= the robot's.")
    velocity: LimitList | None = Field(None, description="Speed limit per joint, rad/s; each > 0 and <= the robot's.")
    acceleration: LimitList | None = Field(None, description="Acceleration limit per joint, rad/s^2; <= the robot's.")
    torque: LimitList | None = Field(None, description="Torque limit per joint, N m; <= the robot's.")


ControlPeriod = Annotated[
    float,
    Field(
        ge=MIN_CONTROL_PERIOD,
        le=10.0,
        allow_inf_nan=False,
        description="How long the answer is applied, s: position limits become the velocity bounds "
        "gain (q_min - q) / h <= theta_dot <= gain (q_max - q) / h over it. Default "
        f"{DEFAULT_CONTROL_PERIOD:g} s (the paper's sampling period).",
    ),
]
PositionLimitGain = Annotated[
    float,
    Field(
        gt=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="Fraction of the gap to a position limit a joint may close per control period "
        f"(0 < gain <= 1; pink's configuration-limit gain). Default {DEFAULT_POSITION_GAIN:g}.",
    ),
]
