"""The paper's case in closed form: a one-dimensional null space, in plain Python floats.

For the 6-D twist task on 7 joints, ker J* is spanned by one unit vector n, and every solution
of J* theta_dot = x_dot is

    theta_dot = p + z n,      p = J*^+ x_dot (eq. 8's particular solution),  z a scalar (rad/s).

Since p is orthogonal to n and |n| = 1, the slack QP (docs/qp.md; :mod:`.problem` has it in
units of v_s) becomes, in rad/s and up to a constant,

    g(z) = 1/2 a z^2 - c z + sum_i [ w_1 v_s e_i+ + 1/2 w_2 (e_i+)^2 ],
    a = 1 + w_c,   c = w_c n^T (theta_dot_now - p),
    e_i = r_i - alpha_i z,   alpha_i = sigma_i n_i,   r_i = v_s (1 + margin) - sigma_i p_i,

(the scaled objective of :mod:`.problem` is g / v_s^2), with z held to the call's window
[z_lo, z_hi]: the box and the slew of :class:`.constraints.QpConstraints` as an interval of z
(:meth:`~.constraints.QpConstraints.window`). Both stages of the exact penalty are closed forms:

* hard (e_i <= 0 for every i): each floor is an interval for z; intersect them with the window
  and clip the unconstrained minimiser c / a into the result (a convex function of one
  variable).
* slack: g is convex and piecewise quadratic, with a breakpoint z_i = r_i / alpha_i where slack i
  becomes active (for z < z_i when alpha_i > 0, for z > z_i when alpha_i < 0). Sweep the
  breakpoints from the left: on the piece with active set S,
  g'(z) = (a + w_2 sum_S alpha^2) z - (c + sum_S alpha (w_1 v_s + w_2 r)); the first piece whose
  stationary point is not to the right of it holds the minimum (at that point, or at the piece's
  left end, a kink). Then clip to the window (the minimum of a convex function over an interval).

Why compiled: seven joints. A numpy call on a 7-vector costs more in call overhead than in
arithmetic, so one pass over the joints (the signs of the keep policy, the intervals, c and the
breakpoints together) is done in the compiled kernel (solvers/native/qp_line.cpp:
solve_line_core, line_answer_core; same maths, same tolerances), and the fast lane makes a
single call for both (:func:`fast_lane`). The general path
(:func:`.backends.nullspace.solve_nullspace`) uses :func:`solve_line` too; both are tested
against the generic QP solvers. Stages cross as ``_native.LineStage``, whose members are named
like :class:`.problem.Stage`'s values; results name their stage by the same str.
"""

from __future__ import annotations

from ... import _native
from .problem import Stage
from .signs import ZERO_FRACTION
from ...band import STILL_JOINT
from ..base import FLOOR_TOLERANCE
from .verify import RESIDUAL_TOLERANCE


def line_parameters(stribeck_velocity: float, floor: float, parameters) -> tuple:
    """The kernel's parameter tuple: v_s, the floor f (rad/s, :attr:`.QpConstraints.floor`) and the
    weights of a :class:`.QpParameters`."""
    advanced = parameters.advanced
    return (stribeck_velocity, floor, advanced.slack_linear_weight, advanced.slack_quadratic_weight,
            parameters.continuity_weight, ZERO_FRACTION, STILL_JOINT)


def solve_line(normal, particular, current, signs, stribeck_velocity: float, constraints, parameters, stage=None):
    """The minimiser z (rad/s along ``normal``) of one stage: ``(stage, z, signs)``.

    Arguments are vectors (lists or arrays of n floats): ``normal`` the unit null vector n (all
    zeros for a square J), ``particular`` p = J^+ x_dot, ``current`` theta_dot_now, ``signs``
    sigma, or None to read them by the ``keep`` policy in the same pass
    (:func:`.signs.choose_signs` defines it; tests check they agree). ``constraints`` the call's
    :class:`.QpConstraints` (z is held to its window: the box and the slew), ``parameters`` its
    :class:`.QpParameters`.

    ``stage`` None: the first feasible of hard and slack (the fast lane); Stage.HARD or
    Stage.SLACK: that stage alone (the backend protocol). ``z`` is None when the stage returned
    is infeasible (for ``stage`` None: slack infeasible, i.e. the box alone cannot be met
    with the task; the relaxed stage is then needed). ``signs`` is the sigma list used (floats).
    """
    code, z, chosen = _native.solve_line(normal, particular, current, signs,
                                         line_parameters(stribeck_velocity, constraints.floor, parameters),
                                         constraints.window(normal, particular), _line_stage(stage))
    return _STAGES[code], z, chosen


def line_answer(jacobian, twist, normal, particular, current, signs, stage, z: float, stribeck_velocity: float,
                constraints, parameters):
    """theta_dot = p + z n, checked, with its slack and objective: ``(dq, slack, objective)``.

    ``dq`` an array (rad/s), ``slack`` a list (rad/s; zero below FLOOR_TOLERANCE v_s, as in the
    general path), ``objective`` the slack QP's objective in v_s units (:meth:`.SlackQp.objective`,
    constants included). None when the answer fails a check of :mod:`.verify` (the same
    tolerances): a non-finite value, a floor below its reported slack, the box of
    ``constraints``, ||J theta_dot - x_dot|| > RESIDUAL_TOLERANCE.
    """
    return _native.line_answer(jacobian, twist, normal, particular, current, constraints.lower, constraints.upper,
                               signs, _line_stage(stage),
                               z, line_parameters(stribeck_velocity, constraints.floor, parameters), FLOOR_TOLERANCE,
                               RESIDUAL_TOLERANCE)


def fast_lane(jacobian, twist, normal, particular, current, stribeck_velocity: float, constraints, parameters):
    """:func:`solve_line` (first feasible stage, keep's signs, within ``constraints.window``) then
    :func:`line_answer`, in one kernel call.

    ``(stage, dq, slack list, signs as +-1 ints, objective)``, or None when the slack stage is
    infeasible or the answer fails its check.
    """
    window = constraints.window(normal, particular)
    answer = _native.qp_lane(jacobian, twist, normal, particular, current, constraints.lower, constraints.upper, None,
                             line_parameters(stribeck_velocity, constraints.floor, parameters), window,
                             FLOOR_TOLERANCE, RESIDUAL_TOLERANCE)
    if answer is None:
        return None
    code, dq, slack, chosen, objective = answer
    return _STAGES[code], dq, slack, chosen, objective


def _line_stage(stage: Stage | None):
    """The kernel's member for a :class:`.problem.Stage` (None: the first feasible stage)."""
    return None if stage is None else _KERNEL_STAGES[stage]


#: Stage -> _native.LineStage (an argument), matched by name: the kernel names its members like
#: Stage's values. Results name their stage as a str, one of those names (_STAGES).
_KERNEL_STAGES = {Stage(name): member for name, member in _native.LineStage.__members__.items()}
_STAGES = {name: Stage(name) for name in _native.LineStage.__members__}
