"""The ``plan`` sign policy: the null-space motion of a plan made for the whole manoeuvre.

A plan (:mod:`solvers.planning`) fixes, for every control step k of a run, the optimising answer
u_k (joint rates, rad/s) and the window weight w_k it was planned with; the command is then the
stepper's blend (:mod:`solvers.stepping`)

    theta_dot_k = w_k u_k + (1 - w_k) J^+ x_dot.

The run's follower (:class:`solvers.planning.follower.PlanFollower`, passed as
``VelocityTask.preview``) hands each call its (u_k, w_k). On this call's line theta_dot = p + z n
(p = J^+ x_dot, n the unit null vector of the measured state) the answer is

    z = n . (u_k - p),

the planned answer projected on the line: on the plant the plan was made for (the kinematic one)
the line is the plan's own and z is the planned value; on another plant the task is met at the
measured state and the null-space motion is the plan's. z is then held to the two bounds every
step of a plan obeys:

* the **command** w z (in the coordinate zeta = w z of the blend) moves every joint by at most
  a_max h from the sequence's previous command (:func:`.constraints.slew_bounds`; h the call period,
  a_max the ``max_acceleration``), the window ramps included. The previous command, not
  theta_dot_now: on the kinematic plant they are one, and on a servo plant whose measured rate
  lags its command a bound around the measured rate pulled the commands off the plan (measured
  on the paper path at 0.1 s: commands up to 0.16 rad/s from the plan's and 5.4 % below v_s,
  against 0.009 rad/s and 2.2 % with the previous command);
* the answer p + z n stays within the joint limits' box; the limits win
  (:func:`.constraints.slew_window`: the nearest point of the box when the two do not meet).

Both bounds are the call's :class:`.constraints.QpConstraints` (its box and its reach), centred on
the previous command instead of theta_dot_now and, for the blend, scaled by w.

Without a follower (a one-step caller: /v1/resolve), past the plan's last step, or without a period
the policy answers exactly as ``interval``. The choice goes through the ``interval`` lane of the
resolver like the preview's, so the checks, statuses and diagnostics are those of every answer.
"""

from __future__ import annotations

import math

from .constraints import null_coordinate, slew_window
from .intervals import IntervalChoice


def planned_choice(task, constraints, parameters) -> IntervalChoice | None:
    """The ``plan`` policy's :class:`.intervals.IntervalChoice` for a task with a 1-D kernel, or
    None where the ``interval`` policy answers (module docstring).

    ``lo``/``hi`` of the choice are NaN (a point of a plan, not an interval), ``count`` 0,
    ``z_now`` the null coordinate of the previous command on this line; ``inside``: every joint of
    the answer at or above the floor v_s (1 + margin).
    """
    follower, period, reach = task.preview, task.period, constraints.reach
    if follower is None or not period or math.isinf(reach):
        return None
    target = follower.target()
    if target is None:
        return None
    planned, weight, previous = target
    normal, particular = task.pinv.null_vector, task.particular
    previous = task.dq_now if previous is None else previous
    n_list, p_list, now_list = normal.tolist(), particular.tolist(), previous.tolist()
    box_lo, box_hi = constraints.box_window(n_list, p_list)
    zeta_now = null_coordinate(n_list, now_list, p_list)
    lo, hi = slew_window(zeta_now, n_list, p_list, now_list, reach, (weight * box_lo, weight * box_hi))
    zeta = weight * float(normal @ (planned - particular))
    z = min(max(zeta, lo), hi) / weight
    speeds = (particular + z * normal).tolist()
    floor = constraints.floor
    signs = [1.0 if v >= 0.0 else -1.0 for v in speeds]
    return IntervalChoice(math.nan, math.nan, signs, zeta_now, z, all(abs(v) >= floor for v in speeds), 0)
