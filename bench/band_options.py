"""Upper bounds of what hold-at-zero and bounded task relaxation can buy, from the recorded tasks
alone (no resolver built on them is run), and what the joints' reversals cost at the acceleration bound.

    python bench/band_options.py [--goals 20] [--control-period 0.1] [--policy interval|preview]

For each manoeuvre (the paper's, then the seeded goals of bench/band_goals.py) one qp run with
the given sign policy, every optimised step's task recorded (bench/slew_floor.py's
RecordingResolver). At its window samples:

* **infeasible**: no theta_dot with J theta_dot = x_dot, every |theta_dot_i| >= v_s and within the
  joint limits' box (the summary's ``band_free_infeasible_fraction``, here from the recorded tasks);
* **hold at zero**: of those, the samples where holding one joint exactly at rest (z = -p_i / n_i)
  leaves every other joint clear and within its limits: pointwise, an upper bound of what
  allowing theta_dot_i = 0 besides |theta_dot_i| >= v_s could gain;
* **task relaxation**: at each infeasible sample, the least task error ||J theta_dot - x_dot||
  (the twist's mixed m/s and rad/s) of a band-free theta_dot within the box: one bounded least
  squares per sign pattern (2^n, scipy's lsq_linear), the least over them; median and worst;
* **reversals**: sign changes of each joint's command inside the window. A reversal passes from
  v_s to -v_s with each step changing theta_dot_i by at most a_max h, so it leaves at least
  ceil(2 v_s / (a_max h)) - 1 samples in the band (one at a_max = 0.05 rad/s^2, h = 0.1 s);
  printed with the share of (joint, window sample) pairs those would be, beside the run's
  ``low_speed_fraction``.

Prints one Markdown table row per manoeuvre, then the totals. Exit 0.
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.band_goals import OFFSET, goal_pose  # noqa: E402
from bench.slew_floor import RecordingResolver  # noqa: E402
from solvers.band import line_intervals  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.base import FLOOR_TOLERANCE  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.resolvers.qp.constraints import joint_limit_box  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402
from solvers.simulation.metrics import window_mask  # noqa: E402


def holds(normal, particular, lower, upper, floor: float) -> bool:
    """Some z holds one joint exactly at rest with every other joint clear and within the box."""
    for i, (n_i, p_i) in enumerate(zip(normal, particular)):
        if abs(n_i) <= 1e-12:
            continue
        speeds = particular + (-p_i / n_i) * normal
        others = np.arange(len(normal)) != i
        if np.all(np.abs(speeds[others]) >= floor) and np.all(speeds >= lower - 1e-12) and np.all(speeds <= upper + 1e-12):
            return True
    return False


def least_task_error(jacobian, twist, lower, upper, floor: float) -> float:
    """min ||J theta_dot - x_dot|| over band-free theta_dot within [lower, upper] (inf: none)."""
    from scipy.optimize import lsq_linear

    best = math.inf
    for signs in itertools.product((1.0, -1.0), repeat=len(lower)):
        lo = np.where(np.array(signs) > 0, floor, lower)
        hi = np.where(np.array(signs) > 0, upper, -floor)
        if np.any(lo > hi):
            continue
        result = lsq_linear(jacobian, twist, bounds=(lo, hi))
        best = min(best, float(np.linalg.norm(jacobian @ result.x - twist)))
    return best


def reversals(dq: np.ndarray) -> int:
    """Sign changes per joint of a command series (exact zeros skipped), summed over joints."""
    count = 0
    for column in dq.T:
        signs = np.sign(column[column != 0.0])
        count += int(np.count_nonzero(signs[1:] != signs[:-1]))
    return count


def analyse(model, scenario, parameters: QpParameters):
    recorder = RecordingResolver(make_resolver("qp", parameters))
    result = simulate(model, scenario, recorder)
    h = scenario.control_period
    t = result.series["t"]
    window = window_mask(t, scenario.window, h)
    steps = np.flatnonzero(result.series["window_weight"] > 0.0)  # the optimised steps of the run
    floor = scenario.stribeck_velocity * (1.0 - FLOOR_TOLERANCE)
    infeasible = held = 0
    errors = []
    for step, task in zip(steps.tolist(), recorder.tasks):
        if not window[step] or task.pinv.null_vector is None:
            continue
        lower, upper = joint_limit_box(task, None) or (np.full(task.dof, -np.inf), np.full(task.dof, np.inf))
        band = line_intervals(task.pinv.null_vector, task.particular, floor, upper, lower)
        if band.feasible:
            continue
        infeasible += 1
        held += holds(task.pinv.null_vector, task.particular, lower, upper, floor)
        errors.append(least_task_error(task.jacobian, task.twist, lower, upper, floor))
    turns = reversals(result.series["dq_cmd"][window])
    per_turn = max(math.ceil(2.0 * scenario.stribeck_velocity / (parameters.max_acceleration * h)) - 1, 1)
    pairs = int(window.sum()) * model.dof
    return result.summary, int(window.sum()), infeasible, held, errors, turns, turns * per_turn / pairs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--policy", choices=("interval", "preview"), default="interval")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    base = Scenario(control_period=args.control_period)
    parameters = QpParameters(sign_policy=args.policy)
    print(f"qp sign_policy {args.policy}, h = {args.control_period:g} s, a_max = {parameters.max_acceleration:g} rad/s², "
          f"kinematic plant")
    print("| manoeuvre | below v_s | infeasible samples | of which a hold at zero clears | least task error "
          "there, median / worst | reversals | their least share in the band |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    manoeuvres = [("paper", base)]
    for seed in range(args.goals):
        offset = np.random.default_rng(seed).uniform(-OFFSET, OFFSET, model.dof)
        manoeuvres.append((f"goal {seed}", base.with_changes(target_pose=goal_pose(model, base, offset))))
    totals = {"samples": 0, "infeasible": 0, "held": 0, "errors": []}
    for name, scenario in manoeuvres:
        summary, samples, infeasible, held, errors, turns, turn_share = analyse(model, scenario, parameters)
        totals["samples"] += samples
        totals["infeasible"] += infeasible
        totals["held"] += held
        totals["errors"] += errors
        spread = f"{statistics.median(errors):.2e} / {max(errors):.2e}" if errors else "–"
        print(f"| {name} | {summary['low_speed_fraction']:.2%} | {infeasible} of {samples} | {held} | {spread} | "
              f"{turns} | {turn_share:.2%} |", flush=True)
    errors = totals["errors"]
    print(f"\nall: {totals['infeasible']} infeasible of {totals['samples']} window samples; a hold at zero clears "
          f"{totals['held']}; least task error median {statistics.median(errors) if errors else math.nan:.2e}, "
          f"90th percentile {np.percentile(errors, 90) if errors else math.nan:.2e}, worst "
          f"{max(errors) if errors else math.nan:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
