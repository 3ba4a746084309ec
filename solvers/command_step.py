"""The compiled command step: one :class:`~solvers.stepping.CommandStepper` step in one compiled call.

``solvers._native.command_step`` (solvers/native/command_step.hpp) is the stepper's step kernel
for kernel (the joint limits' box over h, J^+ x_dot and ker J by the QR route, the qp's lanes,
resolve()'s diagnostics and safety layer, the window blend) for the resolvers whose every
equation has a compiled kernel:

* ``pinv``;
* the ``qp`` on its null-space lanes (:mod:`solvers.resolvers.qp.lanes`) with the ``interval`` or
  ``keep`` sign policy, without ``task_tolerance``, its ``nullspace`` backend first and the
  joint limits as its only velocity bound (:data:`~solvers.resolvers.qp.constraints.VELOCITY_BOUNDS`).

It declines a step those lanes do not answer (a damped or ill-conditioned J*, a kernel that is
not one-dimensional, the qp's general path, a state outside the position limits, malformed
input, a lane answer later than ``time_limit_s``): the Python step answers it, as it answers every
other configuration (one v_s per joint, gpm, ``preview``, ``plan``). A late answer is not
retried in C++ by the stepper: the Python step times its own lane and, late again, hands over to
the next backend (the compiled loop hands such a sample to the stepper, whose compiled attempt is
then the second). The stepper of ``/v1/resolve``, of a stream and of the simulator
calls it first (:meth:`CommandStepper.step`); the compiled simulation loop calls the same C++
function (solvers/native/kinematics/loop.cpp). The Python step (``CommandStepper(...,
compiled=False)``) is its reference: the tests compare whole answers, notes and details included
(tests/solvers/test_command_step.py).

This module turns the kernel's answer into the :class:`~solvers.resolvers.base.ResolveResult`
the Python step gives, with the notes and details written by the same functions.
"""

from __future__ import annotations

import math

from . import _native
from .band import STILL_JOINT
from .limits import MIN_CONTROL_PERIOD, velocity_bounds
from .linalg import SINGULAR_THRESHOLD
from .parameters.notes import Note
from .resolvers.base import (FLOOR_TOLERANCE, NON_FINITE_NOTE, OVERFLOW_NOTE, Diagnostics, ResolveResult, Status,
                             pinv_note, scaled_note, stop_note)
from .resolvers.pinv import PINV, PinvResolver
from .resolvers.qp import QpResolver, backends
from .resolvers.qp.answers import beyond_note, floor_slack_note, held_note, lane_details, slewing_note
from .resolvers.qp.backends.nullspace import solve_nullspace
from .resolvers.qp import constraints
from .resolvers.qp.line import line_parameters
from .resolvers.qp.signs import ZERO_FRACTION
from .resolvers.qp.verify import RESIDUAL_TOLERANCE

#: The compiled step's resolver codes (command_step.hpp's StepPolicy).
STEP_POLICIES = {"pinv": 0, "interval": 1, "keep": 2}
PINV_POLICY = STEP_POLICIES["pinv"]
#: Its status codes, in order (StepStatus).
STATUSES = tuple(Status)


def step_config(resolver, stribeck_velocity, control_period: float, position_gain: float) -> tuple | None:
    """The compiled step's configuration (command_step.hpp's StepConfig) for ``resolver`` with one
    v_s (rad/s), the control period h (s) and the position gain, or None when its steps are not
    compiled (module docstring)."""
    if not (isinstance(stribeck_velocity, float) and 0.0 < stribeck_velocity < math.inf):
        return None  # one v_s per joint, or one the Python step refuses (its failed answer says why)
    if not (MIN_CONTROL_PERIOD <= control_period < math.inf and 0.0 < position_gain <= 1.0):
        return None  # the Python step raises, naming the setting
    vs = stribeck_velocity
    time_limit = math.inf
    if isinstance(resolver, PinvResolver):
        policy, line, acceleration = STEP_POLICIES["pinv"], (vs, vs, 0.0, 0.0, 0.0, ZERO_FRACTION, STILL_JOINT), math.inf
    elif isinstance(resolver, QpResolver) and lanes_compiled(resolver):
        parameters = resolver.parameters
        policy = STEP_POLICIES[parameters.sign_policy]
        line = line_parameters(vs, vs * (1.0 + parameters.margin), parameters)
        acceleration = math.inf if parameters.max_acceleration is None else parameters.max_acceleration
        if parameters.time_limit_s is not None:
            time_limit = parameters.time_limit_s * 1e6
    else:
        return None
    return (policy, line, acceleration, FLOOR_TOLERANCE, RESIDUAL_TOLERANCE, SINGULAR_THRESHOLD, control_period,
            position_gain / control_period, time_limit)


def lanes_compiled(resolver: QpResolver) -> bool:
    """The qp answers from the lanes the compiled step has: ``interval`` or ``keep`` on the
    null-space backend, no task relaxation (``task_tolerance``), the joint limits as the only
    velocity bound, the backend not replaced (fault injection). Checked at every step too: a bound
    or a backend changed after a stepper was made is honoured from its next step on. A
    ``time_limit_s`` is kept: a lane answer slower than it is declined (module docstring)."""
    parameters = resolver.parameters
    return (resolver.lanes is not None and parameters.sign_policy in ("interval", "keep")
            and parameters.task_tolerance is None and backends.BACKENDS.get("nullspace") is solve_nullspace
            and constraints.VELOCITY_BOUNDS == [constraints.joint_limit_box])


def command_step(config: tuple, resolver, settings, jacobian, twist, q, dq_now, weight: float) -> ResolveResult | None:
    """The compiled step's answer as the Python step's :class:`ResolveResult`, or None where it
    declines (module docstring). ``settings`` the stepper's :class:`~solvers.stepping.StepSettings`;
    the rest as :meth:`~solvers.stepping.CommandStepper.step` takes them."""
    if config[0] != PINV_POLICY and not lanes_compiled(resolver):
        return None
    try:
        found = _native.command_step(config, jacobian, twist, q, settings.limits.kinematic_rows, dq_now, weight)
    except (ValueError, TypeError):  # shapes or types the kernel refuses: the Python step's failed
        return None                  # answer says what is wrong (tests/solvers/test_command_step.py)
    if found is None:
        return None
    dq, code, residual, min_abs, below, limited, limit_scale, solve_us, sigma_min, optimised, plain = found
    bounds = _Bounds(settings, q)
    if optimised is None:  # w = 0: J^+ x_dot alone, as resolve(..., optimise=False) answers
        name, notes, details = PINV.name, _notes(plain, bounds), None
    else:
        name, notes = resolver.name, _notes(optimised, bounds)
        details = None if optimised[0] is None else lane_details(optimised[0], *optimised[1:5], config[1][1])
        if plain is not None:  # a blend (stepping.blend)
            notes += map(pinv_note, _notes(plain, bounds))
    diagnostics = Diagnostics(task_residual=residual, sigma_min=sigma_min, damping=0.0, min_abs_dq=min_abs,
                              joints_below_stribeck=below, solve_time_us=solve_us, notes=tuple(notes),
                              limited_joints=limited, limit_scale=limit_scale)
    return ResolveResult(resolver=name, dq=dq, status=STATUSES[code], diagnostics=diagnostics, details=details)


class _Bounds:
    """The step's :class:`~solvers.limits.VelocityBounds`, made on the first note that names a
    limit (most answers name none)."""

    def __init__(self, settings, q):
        self.settings, self.q, self.bounds = settings, q, None

    def describe(self, joints) -> str:
        if self.bounds is None:
            settings = self.settings
            self.bounds = velocity_bounds(settings.limits, self.q, settings.control_period, settings.position_gain)
        return self.bounds.describe(joints)


def _notes(report, bounds: _Bounds) -> list[Note]:
    """The notes of one resolve() of the step, in the order the Python step writes them: the lane's
    (:mod:`solvers.resolvers.qp.lanes`), then the checks' and the safety layer's (resolvers/base.py)."""
    lane, _, _, _, _, active, held, beyond, scale, scaled, non_finite, overflow = report
    notes = []
    if active:
        notes.append(slewing_note(list(active)) if lane == "interval" else floor_slack_note(list(active)))
    if held:
        notes.append(held_note(bounds, held))
    if beyond:
        notes.append(beyond_note(list(beyond)))
    if non_finite:
        notes.append(NON_FINITE_NOTE)
        return notes
    if scale < 1.0:
        notes.append(scaled_note(scale, bounds, scaled) if scale > 0.0 else stop_note(bounds, scaled))
    if overflow:
        notes.append(OVERFLOW_NOTE)
    return notes
