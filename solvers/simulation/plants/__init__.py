"""Plants: what the resolver's joint-rate command does to the arm, one module per plant.

Every plant answers the same four calls from the control loop (:mod:`..runner`), so any resolver
runs on any plant:

* :meth:`Plant.start` at the initial configuration (joints at rest);
* ``q_full`` / ``dq``: the *measured* configuration (Pinocchio layout, base pose included) and
  joint rates at the current control sample, what the resolver and the CLIK see;
* :meth:`Plant.sample` with the resolver's command theta_dot_cmd at that sample: the generalized
  velocity recorded for the sample ([base twist in the base frame; theta_dot]);
* :meth:`Plant.advance` over one control period with the command held (or ramped);
* :meth:`Plant.series` at the end: ``ddq``, ``tau`` (motor), ``friction``, ``bristle`` and
  ``base_acceleration`` at every sample.

Plants: ``kinematic`` (:mod:`.kinematic`: the command is the motion, friction and torques are
computed afterwards) and ``servo`` (:mod:`.servo`: rigid-body dynamics with LuGre friction in the
loop and a torque-limited joint servo tracking the command).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ...model import FreeFloatingModel
from .kinematic import KinematicPlant
from .servo import ServoParameters, ServoPlant

PLANTS = ("kinematic", "servo")


class Plant(Protocol):
    name: str
    q_full: np.ndarray
    dq: np.ndarray

    def start(self, q_full: np.ndarray) -> None: ...

    def sample(self, k: int, dq_cmd: np.ndarray, base_jacobian: np.ndarray) -> np.ndarray: ...

    def advance(self, k: int, dq_cmd: np.ndarray, period: float) -> None: ...

    def series(self, q_series: np.ndarray, v_series: np.ndarray, dq_cmd: np.ndarray) -> dict[str, np.ndarray]: ...


def make_plant(model: FreeFloatingModel, scenario) -> Plant:
    """The plant ``scenario.plant`` names, for one run of ``scenario`` on ``model``."""
    if scenario.plant == "servo":
        return ServoPlant(model, scenario)
    return KinematicPlant(model, scenario)


__all__ = ["PLANTS", "KinematicPlant", "Plant", "ServoParameters", "ServoPlant", "make_plant"]
