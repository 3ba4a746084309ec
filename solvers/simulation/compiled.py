"""The compiled control loop: a run's samples on the kinematic plant, many per compiled call.

:class:`solvers._kinematics.KinematicLoop` (solvers/native/kinematics/loop.cpp) runs the loop of
:mod:`.runner` (measure, kinematics, CLIK twist, one command, record, integrate) with the command
of each step from the compiled command step (:mod:`solvers.command_step`: ``pinv``, and the
``qp`` on its null-space lanes with the ``interval`` or ``keep`` sign policy), the C++ function
the :class:`~solvers.stepping.CommandStepper` of ``/v1/resolve`` and of a stream calls. A step
those lanes do not answer (a damped or ill-conditioned J*, a kernel that is not one-dimensional,
the general QP path, a state outside the position limits) returns to Python: the run's
:class:`~solvers.stepping.CommandStepper` takes that one sample, and the compiled loop goes on
after it.

The Python loop (``runner._control_loop``) is this loop's reference (the tests run both and
compare every series) and runs every other configuration: the servo plant, the ``position`` task,
per-joint v_s, gpm, the qp's ``preview`` and ``plan`` policies, a fault-injected backend.
"""

from __future__ import annotations

import numpy as np

from ..command_step import PINV_POLICY, step_config
from .plants import KinematicPlant


def compiled_loop(model, scenario, resolver, plan, plant, limits, desired, weights: np.ndarray):
    """The run's :class:`solvers._kinematics.KinematicLoop`, or None when this run's loop is the
    Python one (module docstring): ``desired`` the sampled path, ``weights`` the window weights."""
    if plan is not None or not isinstance(plant, KinematicPlant) or scenario.task != "pose":
        return None
    if model.model.nq != 7 + model.dof:  # theta = q_full[7:] (one coordinate per joint)
        return None
    config = step_config(resolver, scenario.stribeck_velocity, scenario.control_period, scenario.position_limit_gain)
    if config is None:
        return None
    # Arms whose every step the compiled step would decline: a square J* (6 joints: no QR route),
    # or, for the qp's lanes, a kernel that is not one-dimensional (6-D task on other than 7 joints).
    if model.dof <= 6 or (config[0] != PINV_POLICY and model.dof != 7):
        return None
    return model.kinematic_loop(config, limits.kinematic_rows, desired, np.ascontiguousarray(weights, dtype=float),
                                scenario.clik_gain)
