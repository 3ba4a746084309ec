"""The compiled control loop: a run's samples on the kinematic plant, many per compiled call.

:class:`solvers._kinematics.KinematicLoop` (solvers/native/kinematics/loop.cpp) runs the loop of
:mod:`.runner` (measure, kinematics, CLIK twist, one command, record, integrate) with the command
of each step from the compiled command step (solvers/native/command_step.hpp), which is the
:class:`~solvers.stepping.CommandStepper` step kernel for kernel for the resolvers whose every
equation has a compiled kernel: ``pinv``, and the ``qp`` answering on its null-space lanes with
the ``interval`` or ``keep`` sign policy (no ``task_tolerance``, no ``time_limit_s``, the
``nullspace`` backend first). A step those lanes do not answer (a damped or ill-conditioned J*, a
kernel that is not one-dimensional, the general QP path, a state outside the position limits)
returns to Python: the run's :class:`~solvers.stepping.CommandStepper` takes that one sample,
and the compiled loop goes on after it.

The Python loop (``runner._control_loop``) is this loop's reference (the tests run both and
compare every series) and runs every other configuration: the servo plant, the ``position`` task,
per-joint v_s, gpm, the qp's ``preview`` and ``plan`` policies, a fault-injected backend.
"""

from __future__ import annotations

import math

import numpy as np

from ..band import STILL_JOINT
from ..linalg import SINGULAR_THRESHOLD
from ..resolvers.base import FLOOR_TOLERANCE
from ..resolvers.pinv import PinvResolver
from ..resolvers.qp import QpResolver
from ..resolvers.qp import backends
from ..resolvers.qp.backends.nullspace import solve_nullspace
from ..resolvers.qp.constraints import VELOCITY_BOUNDS, joint_limit_box
from ..resolvers.qp.line import line_parameters
from ..resolvers.qp.signs import ZERO_FRACTION
from ..resolvers.qp.verify import RESIDUAL_TOLERANCE
from .plants import KinematicPlant

#: The compiled step's resolver codes (command_step.hpp's StepPolicy).
STEP_POLICIES = {"pinv": 0, "interval": 1, "keep": 2}


def step_config(resolver, stribeck_velocity, control_period: float, position_gain: float) -> tuple | None:
    """The compiled step's configuration tuple for ``resolver`` (command_step.hpp's StepConfig), or
    None when its steps are not compiled (module docstring)."""
    if not isinstance(stribeck_velocity, float):
        return None
    vs = stribeck_velocity
    if isinstance(resolver, PinvResolver):
        policy, line, acceleration = STEP_POLICIES["pinv"], (vs, vs, 0.0, 0.0, 0.0, ZERO_FRACTION, STILL_JOINT), math.inf
    elif isinstance(resolver, QpResolver) and _lanes_compiled(resolver):
        parameters = resolver.parameters
        policy = STEP_POLICIES[parameters.sign_policy]
        line = line_parameters(vs, vs * (1.0 + parameters.margin), parameters)
        acceleration = math.inf if parameters.max_acceleration is None else parameters.max_acceleration
    else:
        return None
    return (policy, line, acceleration, FLOOR_TOLERANCE, RESIDUAL_TOLERANCE, SINGULAR_THRESHOLD, control_period,
            position_gain / control_period)


def _lanes_compiled(resolver: QpResolver) -> bool:
    """The qp answers from the lanes the compiled step has: ``interval`` or ``keep`` on the
    null-space backend, nothing the lanes would hand on (a task relaxation, a time limit), the
    joint limits as the only velocity bound, the backend not replaced (fault injection)."""
    parameters = resolver.parameters
    return (resolver.lanes is not None and parameters.sign_policy in ("interval", "keep")
            and parameters.task_tolerance is None and parameters.time_limit_s is None
            and backends.BACKENDS.get("nullspace") is solve_nullspace and VELOCITY_BOUNDS == [joint_limit_box])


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
    return model.kinematic_loop(config, limits.kinematic_rows, desired, np.ascontiguousarray(weights, dtype=float),
                                scenario.clik_gain)
