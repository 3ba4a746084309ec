"""The baseline: the minimum-norm particular solution theta_dot = J^+ x_dot (eq. 8 with k_m = 0)."""

from __future__ import annotations

from ..parameters.pinv import PinvParameters
from .task import Resolution, VelocityTask


class PinvResolver:
    """theta_dot = J^+ x_dot, with the damped SVD pseudo-inverse of :mod:`solvers.linalg`."""

    name = "pinv"

    def __init__(self, parameters: PinvParameters | None = None):
        self.parameters = parameters or PinvParameters()

    def resolve(self, task: VelocityTask) -> Resolution:
        return Resolution(dq=task.particular)  # the task is fresh each call: no copy needed; no details


PINV = PinvResolver()
