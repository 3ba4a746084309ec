"""A toy resolver added through the registry alone, for tests/service/test_registry.py.

It moves along the null space of J by a fixed amount on top of the baseline:

    theta_dot = J^+ x_dot + step * n,     n a unit vector of ker J (the paper's 1-D kernel),

so ``J theta_dot = x_dot`` still holds and ``|theta_dot - J^+ x_dot| = |step|``: both are checked
over HTTP. It is one module (parameters, details, resolver, wire models) and one
:func:`service.resolvers.register_resolver` call; nothing else in the project names it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import Field

from schemas.common import WireModel
from schemas.resolvers import WireResolver
from service.resolvers import register_resolver
from solvers.resolvers import ParameterError, Resolution, ResolverSpec, Status, VelocityTask


@dataclass(frozen=True)
class NullStepParameters:
    step: float = 0.0  # rad/s along the unit null vector

    def __post_init__(self):
        if not math.isfinite(self.step):
            raise ParameterError("step", f"must be finite, got {self.step}", "NullStepParameters")


@dataclass(slots=True)
class NullStepDetails:
    step: float
    kernel_dimension: int


class NullStepResolver:
    name = "null_step"

    def __init__(self, parameters: NullStepParameters):
        self.parameters = parameters

    def resolve(self, task: VelocityTask) -> Resolution:
        normal = task.pinv.null_vector
        if normal is None:
            return Resolution(dq=None, status=Status.FAILED, notes=["null_step needs a 1-D kernel"])
        step = self.parameters.step
        return Resolution(dq=task.particular + step * normal, details=NullStepDetails(step, 1))


class NullStepParams(WireModel):
    step: float = Field(0.0, ge=-1.0, le=1.0, allow_inf_nan=False, description="Step along ker J, rad/s.")


class NullStepWireDetails(WireModel):
    step: float = Field(description="Step taken along ker J, rad/s.")
    kernel_dimension: int = Field(description="Dimension of ker J.")


def register() -> None:
    register_resolver(
        ResolverSpec("null_step", NullStepParameters, NullStepResolver, NullStepDetails),
        WireResolver("null_step", "A fixed step along the null space of J.", NullStepParams, NullStepWireDetails),
    )
