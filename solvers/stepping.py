"""One command of a control loop: everything a step depends on besides the state, in one object.

A resolver answers one instant (:func:`solvers.resolvers.resolve`). A control loop asks it once
per control period ``h`` and wraps each call in the same per-step logic, which lives here:

* the **period** h: the joint limits become a velocity box over h (:func:`solvers.limits.velocity_bounds`),
  and a resolver that bounds how fast its answer moves (the qp's ``max_acceleration``) bounds it
  per h;
* **theta_dot_now**: the joint rates the command starts from (the measured rate, or the previous
  command on a plant that follows its commands exactly, :attr:`CommandStepper.command`);
* the **window weight** w in [0, 1] (the paper's optimisation window [t1, t2] and its ramps,
  :func:`window_weights`): w = 0 is plain pinv (J^+ x_dot, the paper's behaviour outside the
  window), w = 1 the resolver's answer, and in between the blend

      theta_dot = w theta_dot_opt + (1 - w) J^+ x_dot,

  which meets the task because both terms do, and stays within the joint limits' box because a
  box is convex;
* the **history** a look-ahead resolver keeps (the qp's ``preview`` policy,
  :class:`~solvers.resolvers.qp.preview.PathPreview`): one per stepper, fed by every optimising
  step, so a stepper is one sequence of commands; or, for the qp's ``plan`` policy, the follower
  of a plan of the whole manoeuvre (:class:`~solvers.planning.follower.PlanFollower`), told the
  step index, the window weight and the previous command of every step before the resolver is
  asked.

The simulator's loop, the stateless ``/v1/resolve`` route (a stepper without history, one step)
and a streaming session (one stepper per session) all call :meth:`CommandStepper.step`, so a
command sent over the wire and the command the simulator evaluates are computed by the same code
from the same inputs. For the resolvers whose every equation is compiled (pinv, the qp's
``interval`` and ``keep`` lanes) that code is one compiled call (:mod:`.command_step`), the one
the compiled simulation loop makes too; the Python step below is its reference and answers
every step it declines.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .command_step import command_step, step_config
from .limits import DEFAULT_CONTROL_PERIOD, DEFAULT_POSITION_GAIN, velocity_bounds
from .resolvers.base import ResolveResult, Status, command_diagnostics, pinv_note, resolve
from .robot import JointLimits


@dataclass(frozen=True)
class StepSettings:
    """What stays fixed over a sequence of commands.

    Attributes:
        stribeck_velocity: v_s, rad/s: one value, or one per joint (m/s for a prismatic joint).
        control_period: h, s: the time each command is applied for.
        limits: the joint limits every command is kept within (the robot's, possibly tightened).
        position_gain: fraction of the gap to a position limit a joint may close per period.
    """

    stribeck_velocity: float | tuple[float, ...]
    limits: JointLimits
    control_period: float = DEFAULT_CONTROL_PERIOD
    position_gain: float = DEFAULT_POSITION_GAIN


class CommandStepper:
    """The per-step logic around ``resolver`` for one sequence of commands.

    ``history=False`` makes a stepper for one independent step (``/v1/resolve``): a look-ahead
    resolver then has no history to extrapolate and answers as its history-free variant (the
    qp's ``preview`` policy as ``interval``). ``plan`` (a :class:`~solvers.planning.plan.Plan`)
    makes the stepper follow it: its follower is the history the resolver is given.
    ``compiled=False`` takes every step in Python (the compiled step's reference).

    Attributes:
        resolver: the resolver of the optimising steps.
        settings: the :class:`StepSettings`.
        preview: the look-ahead state this sequence feeds (or the plan's follower), or None.
        command: the last command, rad/s (zeros before the first step).
        steps: how many steps were taken.
        compiled_config: the compiled step's configuration (:func:`.command_step.step_config`), or
            None: every step in Python.
    """

    __slots__ = ("resolver", "settings", "preview", "command", "steps", "compiled_config")

    def __init__(self, resolver, settings: StepSettings, dof: int, *, history: bool = True, plan=None,
                 compiled: bool = True):
        self.resolver = resolver
        self.settings = settings
        path_preview = getattr(resolver, "path_preview", None) if history else None
        if plan is not None:
            self.preview = plan.follower()
        else:
            self.preview = path_preview() if callable(path_preview) else None
        self.command = np.zeros(dof)
        self.steps = 0
        # None: no compiled step for this resolver, a look-ahead history, or ``compiled`` false
        self.compiled_config = step_config(resolver, settings.stribeck_velocity, settings.control_period,
                                           settings.position_gain) if compiled and self.preview is None else None

    def step(self, jacobian: np.ndarray, twist: np.ndarray, q, dq_now: np.ndarray,
             window_weight: float = 1.0) -> ResolveResult:
        """The command for one state: J (the task Jacobian at it, J* of eq. 4 or its position
        rows), the commanded twist (inertial frame), the joint angles ``q`` (rad, for the joint
        limits' box), theta_dot_now (rad/s) and the window weight w in [0, 1].

        The result's diagnostics describe the command sent: for 0 < w < 1 its residual, speeds and
        limits are those of the blend, its time the sum of both solves, its status the worse of the
        two (a failed one fails the step: its zero command, with that answer's diagnostics, is the
        command; a zero command is no term of a task-meeting blend).
        """
        settings = self.settings
        if self.compiled_config is not None:
            result = command_step(self.compiled_config, self.resolver, settings, jacobian, twist, q, dq_now,
                                  window_weight)
            if result is not None:
                self.command = result.dq
                self.steps += 1
                return result
        h = settings.control_period
        bounds = velocity_bounds(settings.limits, q, h, settings.position_gain)
        v_s = settings.stribeck_velocity
        begin = getattr(self.preview, "begin", None)  # a plan's follower: which step, weight, last command
        if begin is not None:
            begin(self.steps, window_weight, self.command)
        if window_weight > 0.0:
            result = resolve(self.resolver, jacobian, twist, dq_now, v_s, optimise=True, period=h, bounds=bounds,
                             preview=self.preview)
            if window_weight < 1.0:
                plain = resolve(self.resolver, jacobian, twist, dq_now, v_s, optimise=False, bounds=bounds)
                result = blend(result, plain, window_weight, jacobian, twist, v_s)
        else:
            result = resolve(self.resolver, jacobian, twist, dq_now, v_s, optimise=False, bounds=bounds)
        self.command = result.dq
        self.steps += 1
        return result


def blend(optimised: ResolveResult, plain: ResolveResult, weight: float, jacobian, twist,
          stribeck_velocity) -> ResolveResult:
    """``weight`` theta_dot_opt + (1 - weight) J^+ x_dot, with the diagnostics of that command."""
    notes = (*optimised.diagnostics.notes, *map(pinv_note, plain.diagnostics.notes))
    failed = next((part for part in (optimised, plain) if part.status is Status.FAILED), None)
    if failed is not None:  # the blend is the failed part's zero command, with its diagnostics
        dq = np.zeros_like(optimised.dq)
        status = Status.FAILED
        residual, min_abs_dq, below = (failed.diagnostics.task_residual, failed.diagnostics.min_abs_dq,
                                       failed.diagnostics.joints_below_stribeck)
    else:
        dq = weight * optimised.dq + (1.0 - weight) * plain.dq
        status = Status.DEGRADED if Status.DEGRADED in (optimised.status, plain.status) else Status.OK
        residual, min_abs_dq, below = command_diagnostics(jacobian, twist, dq, stribeck_velocity)
    first, second = optimised.diagnostics, plain.diagnostics
    diagnostics = replace(
        first,
        task_residual=residual,
        min_abs_dq=min_abs_dq,
        joints_below_stribeck=below,
        solve_time_us=first.solve_time_us + second.solve_time_us,
        notes=notes,
        limited_joints=tuple(sorted(set(first.limited_joints).union(second.limited_joints))),
        limit_scale=min(first.limit_scale, second.limit_scale),
    )
    return replace(optimised, dq=dq, status=status, diagnostics=diagnostics)


def window_weights(t: np.ndarray, window: tuple[float, float], blend_time: float, period: float) -> np.ndarray:
    """The window weight at each sample time ``t`` (s) of a loop of ``period`` h: 1 in [t1, t2],
    ramping smoothly to 0 over ``blend_time`` seconds before t1 and after t2 (smoothstep
    3x^2 - 2x^3: the weight and its rate are continuous), 0 elsewhere; with ``blend_time`` 0, 1
    in [t1, t2] and 0 outside (the paper's switch). "In [t1, t2]" allows 1e-9 of h (or of the
    ramp, when longer), so that 3.0 s at h = 0.1 s, computed as 30 x 0.1, is inside.
    """
    t = np.asarray(t, dtype=float)
    t1, t2 = window
    slack = 1e-9 * max(blend_time, period)
    inside = (t >= t1 - slack) & (t <= t2 + slack)
    if blend_time <= 0.0:
        return inside.astype(float)
    before = np.clip((t - (t1 - blend_time)) / blend_time, 0.0, 1.0)
    after = np.clip(((t2 + blend_time) - t) / blend_time, 0.0, 1.0)
    ramp = np.minimum(before, after)
    weights = ramp * ramp * (3.0 - 2.0 * ramp)
    weights[inside] = 1.0
    return weights
