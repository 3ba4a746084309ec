"""How long planning the paper's 40 s manoeuvre takes, against the default qp's 40 s simulation.

    python bench/bench_plan.py [--repeats 3] [--plan-repeats 1]

In one run, interleaved so that the machine's load affects both alike: the default qp's
simulation of the 40 s paper scenario (kinematic plant, LuGre friction, torques) at 1 kHz (the
40 s simulation of bench/bench_simulation.py and the README) and at the plan's 10 Hz, median wall
time of ``--repeats``; and the plan of the paper scenario at 10 Hz (``plan_manoeuvre``, default
search), median of ``--plan-repeats``, with its passes and candidate evaluations. Prints the
ratios plan / qp simulation for both periods; the product target is plan <= 30x the qp's 40 s
simulation. Also the time per candidate evaluation (the search's unit of work).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.planning import plan_manoeuvre  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

#: The product target: planning the 40 s manoeuvre within this many qp 40 s simulations.
TARGET_RATIO = 30.0


def _timed(work) -> float:
    started = time.perf_counter()
    work()
    return time.perf_counter() - started


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--plan-repeats", type=int, default=1)
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    qp = make_resolver("qp")
    fast, paper = Scenario(control_period=1e-3), Scenario()
    simulate(model, paper, qp)  # warm-up: first calls' set-up
    sims = {0.001: [], 0.1: []}
    plans, last = [], None
    for i in range(max(args.repeats, args.plan_repeats)):
        if i < args.repeats:
            sims[0.001].append(_timed(lambda: simulate(model, fast, qp)))
            sims[0.1].append(_timed(lambda: simulate(model, paper, qp)))
        if i < args.plan_repeats:
            started = time.perf_counter()
            last = plan_manoeuvre(model, paper)
            plans.append(time.perf_counter() - started)
    plan = statistics.median(plans)
    evaluations = sum(report.evaluations for report in last.search.passes)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"40 s paper scenario; load average {load:.2f} ({os.cpu_count()} cores)")
    for period, times in sims.items():
        median = statistics.median(times)
        print(f"  default qp simulation at h = {period:g} s: median {median:.3f} s of {len(times)} "
              f"[min {min(times):.3f}, max {max(times):.3f}]; plan / it = {plan / median:.1f}x")
    print(f"  plan at h = 0.1 s: median {plan:.2f} s of {len(plans)}; {len(last.search.passes)} passes, "
          f"{evaluations} candidate evaluations, {1e6 * plan / evaluations:.0f} us each (rollouts included); "
          f"below v_s {last.summary['low_speed_fraction']:.2%}")
    ratio = plan / statistics.median(sims[0.001])
    print(f"target plan <= {TARGET_RATIO:g}x the qp's 40 s simulation (1 kHz): {ratio:.1f}x, "
          f"{'met' if ratio <= TARGET_RATIO else 'NOT met'}; against the 10 Hz simulation "
          f"{plan / statistics.median(sims[0.1]):.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
