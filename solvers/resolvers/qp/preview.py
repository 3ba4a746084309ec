"""The ``preview`` sign policy: choose the null-space motion by looking ahead along the path.

Along a one-dimensional null space every task solution is theta_dot = p + z n (p = J^+ x_dot, n
the unit null vector, z in rad/s). The ``interval`` policy (:mod:`.intervals`) chooses z from the
present step alone: it learns that its band-free interval is closing only when it has closed, and
with a bounded acceleration it then crosses the band on its way to the next one. ``preview``
plans z by dynamic programming over a horizon of predicted tasks j = 0 (this call), 1 .. H
(``preview.step`` = Delta apart, H = preview.horizon / preview.step):

    minimise   sum_j c_j(z_j),
    c_j(z) = #{i : |theta_i| < v_s}
             + MARGIN_WEIGHT sum_i max(0, 1 - |theta_i| / f)      (f = v_s (1 + margin))
             + SPEED_WEIGHT  sum_i (theta_i / b_i)^2              (b_i the joint's speed bound)
             + BEYOND_LIMITS [theta outside the joint limits' box],   theta = p_j + z n_j,
    z_0 in this call's slew window (every joint within a_max h of theta_dot_now, h the call
    period, and within the limits' box), |z_j - z_{j-1}| <= a_max Delta / max_i |n_ji|.

The count of joints in the band decides first: both weights are 1e-4, so the other terms add
up to less than one joint-sample over any horizon the parameters allow (<= 100 steps). The
margin term keeps joints clear of the floor the answer aims for; the speed term is the
tracking term's role in the QP (without it the plan drifts to the speed limits, where the
limits then hold joints and make velocity jumps). The value function is computed backwards on a
grid of z (spacing the smallest reach / GRID_CELLS_PER_REACH, coarser if that would take more
than MAX_GRID_CELLS) with a sliding minimum per step;
z_0 is chosen among candidates in the slew window evaluated directly; among equal costs the
candidate nearest the QP's own minimiser (the continuity target c / a of :mod:`.line`) wins.

:func:`plan_null_path` is the reference, in numpy; the plans are made by its compiled twin
``solvers._native.plan_null_path`` (solvers/native/preview.cpp, same arguments, tested against it).

Predicted tasks (:class:`PathPreview`): p and n extrapolated linearly in time at their rate over
the last ``preview.step`` of calls; the speed bounds held at this call's.

How the plan is used depends on the call period h:

* h close to Delta (h >= 3/4 Delta; the simulator's 0.1 s with the default step): a plan at
  every call. When its z_0 lies in the band-free interval the present velocity is in (nothing to
  anticipate), the ``interval`` policy answers (it rides the interval smoothly); otherwise the
  plan's z_0 is the answer (leaving early, or towards another interval).
* h shorter: a plan every Delta seconds, each starting where the previous one was heading (so
  the command's acceleration changes at plan points only); between plans each call aims at the
  planned joint velocity, interpolated linearly in time and projected on its own line, within
  its slew window.

Only the caller of a sequence of tasks can preview: the simulator gives each run a fresh
:class:`PathPreview` (``VelocityTask.preview``). A task without one (every /v1/resolve request:
one step, no history) is answered exactly as by the ``interval`` policy.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ... import _native
from ...band import line_intervals
from ...band import sliding_minimum as _sliding_minimum
from .constraints import null_coordinate
from .intervals import IntervalChoice

#: Weight of the margin shortfall per joint and step (module docstring).
MARGIN_WEIGHT = 1e-4
#: Weight of (theta_i / b_i)^2 per joint and step (module docstring).
SPEED_WEIGHT = 1e-4
#: Cost of a step whose z leaves the joint limits' box (an extrapolated task may have no z within
#: it at all, so this is a cost, not a constraint).
BEYOND_LIMITS = 1e6
#: Grid cells per step reach: the plan's resolution in z is reach / GRID_CELLS_PER_REACH.
GRID_CELLS_PER_REACH = 8
#: At most this many grid cells (a coarser grid beyond): the plan's work and memory stay bounded
#: whatever the reaches (a tiny preview.step beside a wide slew window would ask for billions).
MAX_GRID_CELLS = 1024
#: A call period at least this fraction of ``preview.step`` plans at every call.
EVERY_CALL = 0.75
#: Costs equal within this count as a tie (the costs are counts plus multiples of 1e-4 weights).
_TIE = 1e-9


@dataclass(frozen=True)
class PlannedStep:
    """One plan: z_0 for this call, the joint velocities planned now and for the next predicted
    task (rad/s), and the plan's total cost."""

    z: float
    now: np.ndarray
    next: np.ndarray
    cost: float


def stage_costs(z: np.ndarray, normal: np.ndarray, particular: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                stribeck_velocity: float, floor: float) -> np.ndarray:
    """c_j(z) of the module docstring at each z of ``z`` (G,) for one task: (G,) costs."""
    speeds = particular[None, :] + z[:, None] * normal[None, :]
    magnitude = np.abs(speeds)
    bound = np.maximum(np.abs(lower), np.abs(upper))
    scale = np.where(np.isfinite(bound) & (bound > 0.0), 1.0 / np.where(bound > 0.0, bound, 1.0), 0.0)
    cost = (magnitude < stribeck_velocity).sum(axis=1).astype(float)
    cost += MARGIN_WEIGHT * np.maximum(1.0 - magnitude / floor, 0.0).sum(axis=1)
    cost += SPEED_WEIGHT * ((speeds * scale[None, :]) ** 2).sum(axis=1)
    beyond = ((speeds < lower[None, :] - 1e-12) | (speeds > upper[None, :] + 1e-12)).any(axis=1)
    return cost + BEYOND_LIMITS * beyond


def plan_null_path(window: tuple[float, float], target: float, normals, particulars, lowers, uppers,
                   stribeck_velocity: float, floor: float, reaches) -> PlannedStep:
    """The dynamic programme of the module docstring over tasks 0 .. H.

    ``window`` (lo, hi), lo <= hi: where z_0 may be; ``target``: the tie-break point for z_0;
    ``normals``, ``particulars``, ``lowers``, ``uppers``: (H + 1, n) arrays, row 0 this call's
    task, each normal a unit vector with a sign consistent with row 0's; ``reaches`` (H,) > 0: how
    far z may move from task j to task j + 1 (rad/s along n).
    """
    normals, particulars = np.asarray(normals, dtype=float), np.asarray(particulars, dtype=float)
    lowers, uppers = np.asarray(lowers, dtype=float), np.asarray(uppers, dtype=float)
    reaches = np.asarray(reaches, dtype=float)
    lo, hi = window
    candidates = np.unique(np.clip(np.append(np.linspace(lo, hi, 2 * GRID_CELLS_PER_REACH + 1), target), lo, hi))
    totals = stage_costs(candidates, normals[0], particulars[0], lowers[0], uppers[0], stribeck_velocity, floor)
    steps = len(reaches)
    next_z = candidates
    if steps > 0:
        total_reach = float(reaches.sum())
        spacing = max(float(reaches.min()) / GRID_CELLS_PER_REACH, (hi - lo + 2.0 * total_reach) / MAX_GRID_CELLS, 1e-15)
        cells = int(math.ceil((hi - lo + 2.0 * total_reach) / spacing)) + 1
        grid = lo - total_reach + spacing * np.arange(cells)
        value = stage_costs(grid, normals[steps], particulars[steps], lowers[steps], uppers[steps], stribeck_velocity,
                            floor)
        for j in range(steps - 1, 0, -1):  # V_j = c_j + the best V_{j+1} within reach
            value = _sliding_minimum(value, int(reaches[j] / spacing)) + \
                stage_costs(grid, normals[j], particulars[j], lowers[j], uppers[j], stribeck_velocity, floor)
        width = int(reaches[0] / spacing)  # z_0 -> the best V_1 within reaches[0]
        centres = np.rint((candidates - grid[0]) / spacing).astype(int).tolist()
        next_z = np.empty(len(candidates))
        for c, middle in enumerate(centres):
            a, b = max(middle - width, 0), min(middle + width, cells - 1)
            segment = value[a:b + 1]
            least = segment.min()
            ties = np.flatnonzero(segment <= least + _TIE) + a
            next_z[c] = grid[ties[np.argmin(np.abs(ties - middle))]]  # the least motion among equals
            totals[c] += least
    least = totals.min()
    ties = np.flatnonzero(totals <= least + _TIE)
    pick = int(ties[np.argmin(np.abs(candidates[ties] - target))])
    z = float(candidates[pick])
    now = particulars[0] + z * normals[0]
    following = now if steps == 0 else particulars[1] + next_z[pick] * normals[1]
    return PlannedStep(z, now, following, float(least))


class PathPreview:
    """What one caller of a task sequence knows ahead: its recent tasks, extrapolated, and its plan.

    One per run (the simulator makes a fresh one for each): it keeps state between calls. The
    ``preview`` policy passes every task through :meth:`observe` (the QP resolver does, first
    thing) and then asks :func:`preview_for_task` for z.
    """

    def __init__(self, horizon: float, step: float):
        if not (step > 0.0 and horizon >= step):
            raise ValueError(f"preview needs 0 < step <= horizon, got step {step!r}, horizon {horizon!r}")
        self.horizon, self.step = float(horizon), float(step)
        self.steps = int(round(horizon / step))
        self.time = 0.0  # s since the first call, advanced by each call's period
        self.sign = 1.0  # +-1: the last task's normal times sign is the plan's direction
        self._history: deque = deque()  # (time, p, n aligned), the last step's worth of calls
        self._plan: PlannedStep | None = None
        self._planned_at = -math.inf

    def observe(self, normal: np.ndarray, particular: np.ndarray, period: float) -> None:
        """Record this call's task (n, p; the time advances by ``period``) and set :attr:`sign`,
        which aligns ``normal`` with the previous calls' (ker J's unit vector has no sign)."""
        self.sign = 1.0
        if self._history:
            self.time += period
            if float(normal @ self._history[-1][2]) < 0.0:
                self.sign = -1.0
        self._history.append((self.time, particular.copy(), self.sign * normal))
        while len(self._history) > 2 and self._history[1][0] <= self.time - self.step + 1e-12:
            self._history.popleft()  # keep one sample at least a step old: the rates' baseline

    def predicted(self, lower: np.ndarray, upper: np.ndarray):
        """(normals, particulars, lowers, uppers), rows 0 .. H: this call's task, then the tasks
        extrapolated ``step``, 2 ``step``, ... ahead; the bounds held at this call's."""
        now, p, n = self._history[-1]
        then, p_then, n_then = self._history[0]
        elapsed = now - then
        offsets = self.step * np.arange(self.steps + 1)[:, None]
        if elapsed > 0.0:
            particulars = p[None, :] + offsets * ((p - p_then) / elapsed)[None, :]
            normals = n[None, :] + offsets * ((n - n_then) / elapsed)[None, :]
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        else:
            particulars = np.repeat(p[None, :], self.steps + 1, axis=0)
            normals = np.repeat(n[None, :], self.steps + 1, axis=0)
        rows = self.steps + 1
        return normals, particulars, np.repeat(lower[None, :], rows, axis=0), np.repeat(upper[None, :], rows, axis=0)

    def follows_plans(self, period: float) -> bool:
        """Calls between plans follow the last plan (a call period shorter than EVERY_CALL steps)."""
        return period < EVERY_CALL * self.step

    def plan_due(self, period: float) -> bool:
        """A new plan is made at this call (every ``step`` seconds, and at the first call)."""
        return self._plan is None or self.time - self._planned_at >= self.step - 0.5 * period

    def replan(self, window: tuple[float, float], target: float, lower: np.ndarray, upper: np.ndarray,
               stribeck_velocity: float, floor: float, max_acceleration: float, period: float) -> PlannedStep:
        """A new plan from this call (in the aligned coordinate; ``window`` and ``target`` too).

        With a call period shorter than EVERY_CALL steps the plan starts where the previous one
        was heading (:meth:`follow`), not anywhere in the window.
        """
        normals, particulars, lowers, uppers = self.predicted(lower, upper)
        reaches = max_acceleration * self.step / np.abs(normals[1:]).max(axis=1)
        if self._plan is not None and self.follows_plans(period):
            start = self.follow(window)
            window = (start, start)
        # the compiled twin of plan_null_path (solvers/native/preview.cpp; same arguments, tested equal)
        self._plan = PlannedStep(*_native.plan_null_path(window, target, normals, particulars, lowers, uppers,
                                                         stribeck_velocity, floor, reaches))
        self._planned_at = self.time
        return self._plan

    def follow(self, window: tuple[float, float]) -> float:
        """z aiming at the current plan's joint velocity for now (interpolated linearly in time
        between its two planned steps, projected on this call's line), within ``window``."""
        _, p, n = self._history[-1]
        fraction = (self.time - self._planned_at) / self.step
        planned = self._plan.now + fraction * (self._plan.next - self._plan.now)
        return min(max(float(n @ (planned - p)), window[0]), window[1])


def preview_for_task(task, constraints, parameters):
    """The ``preview`` policy's :class:`.intervals.IntervalChoice` for a task with a 1-D kernel,
    or None where the ``interval`` policy answers: no preview (``task.preview`` None: a one-step
    caller), no period or no ``max_acceleration`` (the reach would be unbounded), or a plan that
    stays in the present band-free interval (module docstring).

    The task must already have passed :meth:`PathPreview.observe`. ``lo``/``hi`` of the choice
    are NaN (the answer is a point of a plan, not an interval), ``count`` 0; ``inside``: every
    joint at or above the floor v_s (1 + margin).
    """
    preview, period, accel = task.preview, task.period, parameters.max_acceleration
    if preview is None or not period or accel is None:
        return None
    normal, particular, current = task.pinv.null_vector, task.particular, task.dq_now
    lower, upper = constraints.box()
    vs = task.stribeck_velocity
    floor = constraints.floor
    n_list, p_list, now_list = normal.tolist(), particular.tolist(), current.tolist()
    z_now = null_coordinate(n_list, now_list, p_list)
    lo, hi = constraints.window(n_list, p_list)
    if lo > hi:  # no z within the box: the task is infeasible within the limits, the general path answers
        return None
    target = parameters.continuity_weight * z_now / (1.0 + parameters.continuity_weight)  # c / a of .line
    sign = preview.sign
    window = (lo, hi) if sign > 0.0 else (-hi, -lo)  # in the plan's coordinate, along sign n
    if preview.plan_due(period):
        z = sign * preview.replan(window, sign * target, lower, upper, vs, floor, accel, period).z
        if not preview.follows_plans(period) and _stays(n_list, p_list, lower, upper, floor, z_now, z):
            return None
    else:
        z = sign * preview.follow(window)
    speeds = (particular + z * normal).tolist()
    signs = [1.0 if v >= 0.0 else -1.0 for v in speeds]
    inside = all(abs(v) >= floor for v in speeds)
    return IntervalChoice(math.nan, math.nan, signs, z_now, z, inside, 0)


def _stays(normal, particular, lower, upper, floor: float, z_now: float, z: float) -> bool:
    """z lies in the band-free interval z_now is in (or, with z_now in none, in some interval)."""
    intervals = line_intervals(normal, particular, floor, upper, lower).intervals
    home = [(a, b) for a, b in intervals if a <= z_now <= b]
    return any(a <= z <= b for a, b in (home or intervals))
