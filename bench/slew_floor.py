"""One qp run and, on its own states, the least share below v_s reachable at its acceleration bound
(for those states only: another null-space motion visits other states; bench/plan_table.py has
the planner's closed-loop result beside it).

:func:`run_with_slew_floor` runs a scenario with a qp resolver that records every optimised
step's task (J^+ x_dot, ker J and the joint limits' velocity box, as the resolver received
them), then gives those states to ``solvers.band.slew_limited_floor`` with reach
a_max h / max_i |n_i| per step (no joint's null-space rate changes by more than a_max h, a_max
the resolver's own ``max_acceleration``), counting the window samples (t1 <= t <= t2) and
starting from pinv (z = 0) at the first optimised step (the window ramp before t1). The answer
is a resolver knowing the whole path in advance *and keeping this run's states*: an estimate of
the floor at bounded acceleration for these states (the task's own change per step is not
charged to the slew, z is on a grid), not a proof, and not a floor for a motion that reaches
other states. Used by bench/band_preview.py (the paper's path) and bench/band_goals.py (random goals).
"""

from __future__ import annotations

import numpy as np

from solvers.band import slew_limited_floor
from solvers.resolvers import make_resolver
from solvers.resolvers.base import FLOOR_TOLERANCE
from solvers.resolvers.qp import QpParameters
from solvers.simulation import simulate
from solvers.simulation.metrics import window_mask


class RecordingResolver:
    """Delegates to ``inner`` and keeps every task it is given (the optimised steps, in order)."""

    def __init__(self, inner):
        self.inner, self.name, self.parameters, self.tasks = inner, inner.name, inner.parameters, []

    def resolve(self, task):
        self.tasks.append(task)
        return self.inner.resolve(task)


def run_with_slew_floor(model, scenario, parameters: QpParameters, **simulate_options):
    """``(result, least)``: the qp run with ``parameters`` and its slew-limited floor, a share of
    (joint, window sample) pairs like ``low_speed_fraction`` (-1 when no path stays in the box).

    ``simulate_options`` go to :func:`solvers.simulation.simulate` (e.g. ``band_limit``).
    ``parameters.max_acceleration`` must be set: without it the reach is unbounded and the
    estimate is the pointwise ``low_speed_fraction_floor``.
    """
    if parameters.max_acceleration is None:
        raise ValueError("run_with_slew_floor needs QpParameters.max_acceleration (the slew bound)")
    recorder = RecordingResolver(make_resolver("qp", parameters))
    result = simulate(model, scenario, recorder, **simulate_options)
    h, tasks = scenario.control_period, recorder.tasks
    t = result.series["t"]
    window = window_mask(t, scenario.window, h)
    # the steps the resolver was asked to optimise: the run's own window weights above 0
    steps = np.flatnonzero(result.series["window_weight"] > 0.0)
    if len(steps) != len(tasks):
        raise RuntimeError(f"{len(tasks)} recorded tasks for {len(steps)} optimised steps")
    normals = np.array([task.pinv.null_vector for task in tasks])
    reach = parameters.max_acceleration * h / np.abs(normals).max(axis=1)
    counted = window[steps]
    pairs = slew_limited_floor(normals, [task.particular for task in tasks], [task.bounds.lower for task in tasks],
                               [task.bounds.upper for task in tasks],
                               scenario.stribeck_velocity * (1.0 - FLOOR_TOLERANCE), reach, counted)
    least = pairs / (counted.sum() * model.dof) if pairs >= 0 else -1.0
    return result, least
