"""What bounded acceleration costs: the band-free qp against the least share below v_s that any
resolver moving along ker J at that acceleration could have had, knowing the whole path.

    python bench/band_preview.py [--control-period 0.1] [--accelerations 0.02 0.05 0.08 0.2]

For each a_max: the paper scenario (kinematic plant) with the band-free qp of bench/band_table.py
at ``max_acceleration`` = a_max, then, on that run's own states (every optimised step's J^+ x_dot,
ker J and joint-limit box, recorded as the resolver received them), ``solvers.band.slew_limited_floor``
with reach a_max h / max_i |n_i| per step, counting the window samples and starting from pinv
(z = 0) where the optimisation starts (window_blend before t1). Printed: the run's
``low_speed_fraction``, peak |tau| and torque variation beside that estimate (Markdown).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.band_table import BAND_FREE  # noqa: E402
from solvers.band import slew_limited_floor  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.base import FLOOR_TOLERANCE  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402


class RecordingResolver:
    """Delegates to ``inner`` and keeps every task it is given (the optimised steps, in order)."""

    def __init__(self, inner):
        self.inner, self.name, self.parameters, self.tasks = inner, inner.name, inner.parameters, []

    def resolve(self, task):
        self.tasks.append(task)
        return self.inner.resolve(task)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--accelerations", type=float, nargs="+", default=[0.02, 0.05, 0.08, 0.2])
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    scenario = Scenario(control_period=args.control_period)
    h, (t1, t2) = scenario.control_period, scenario.window
    print(f"h = {h:g} s, kinematic plant")
    print("| max_acceleration (rad/s²) | band-free qp below v_s | least possible at that acceleration (estimate) | "
          "peak abs(τ) (N m) | Σ torque variation (N m) | jumps |")
    print("|---|---|---|---|---|---|")
    for accel in args.accelerations:
        recorder = RecordingResolver(make_resolver("qp", QpParameters(**{**BAND_FREE, "max_acceleration": accel})))
        s = simulate(model, scenario, recorder).summary
        tasks = recorder.tasks
        first = int(round((t1 - recorder.parameters.window_blend) / h))  # the first optimised step
        t = (first + np.arange(len(tasks))) * h
        normals = np.array([task.pinv.null_vector for task in tasks])
        reach = accel * h / np.abs(normals).max(axis=1)
        counted = (t >= t1 - 1e-9) & (t <= t2 + 1e-9)
        pairs = slew_limited_floor(normals, [task.particular for task in tasks], [task.bounds.lower for task in tasks],
                                   [task.bounds.upper for task in tasks],
                                   scenario.stribeck_velocity * (1.0 - FLOOR_TOLERANCE), reach, counted)
        least = pairs / (counted.sum() * model.dof)
        print(f"| {accel:g} | {s['low_speed_fraction']:.2%} | {least:.2%} | {max(s['peak_tau']):.3g} | "
              f"{sum(s['torque_total_variation']):.4g} | {s['velocity_jumps']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
