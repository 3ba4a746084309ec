"""A toy resolver added by the recipe of CONTRIBUTING.md, for tests/service/test_registry.py.

It moves along the null space of J by a fixed amount on top of the baseline:

    theta_dot = J^+ x_dot + step * n,     n a unit vector of ker J (the paper's 1-D kernel),

so ``J theta_dot = x_dot`` still holds and ``|theta_dot - J^+ x_dot| = |step|``: both are checked
over HTTP. It is one module (parameters, details, resolver) and one :func:`register` call: the
wire block, the details block, the routes, the stream, the simulator and the CLI all follow.
"""

from __future__ import annotations

from dataclasses import dataclass

from solvers.parameters import ResolverSpec, check, detail, parameter, register
from solvers.resolvers import Resolution, Status, VelocityTask


@dataclass(frozen=True)
class NullStepParameters:
    """A fixed step along the null space of J."""

    step: float = parameter(0.0, "Step along ker J, rad/s.", ge=-1.0, le=1.0)

    def __post_init__(self):
        check(self)


@dataclass(slots=True)
class NullStepDetails:
    """What the null step did."""

    step: float = detail("Step taken along ker J, rad/s.")
    kernel_dimension: int = detail("Dimension of ker J.")


class NullStepResolver:
    name = "null_step"

    def __init__(self, parameters: NullStepParameters):
        self.parameters = parameters

    def resolve(self, task: VelocityTask) -> Resolution:
        normal = task.pinv.null_vector
        if normal is None:
            return Resolution(dq=None, status=Status.FAILED, notes=["null_step needs a 1-D kernel"])
        step = self.parameters.step
        return Resolution(dq=task.particular + step * normal, details=NullStepDetails(step=step, kernel_dimension=1))


def register_toy() -> None:
    register(ResolverSpec("null_step", "A fixed step along the null space of J.", NullStepParameters,
                          NullStepResolver, NullStepDetails))
