"""Benchmark: wall time of the paper's 40 s scenario at 1 kHz, friction and torques on.

    .venv/bin/python bench/bench_simulation.py                 # qp against the pinv baseline
    .venv/bin/python bench/bench_simulation.py --resolvers pinv gpm qp --repeats 5 --json out.json
    .venv/bin/python bench/bench_simulation.py --control-period 0.01 --resolvers qp --plants kinematic servo
    .venv/bin/python bench/bench_simulation.py --control-period 0.1 --qp '{"sign_policy": "preview"}' --qp '{"task_tolerance": 3e-3}'

Targets: <= 2.0 s with the QP resolver at 1 kHz on the kinematic plant; <= 3 s (stretch 1 s) with
qp at 100 Hz on the servo plant (``--plants``), on the project's 2-core machine. Every (plant,
resolver) pair is run ``--repeats`` times after a warm-up; the report gives the median, min and max
wall time, the ratio to the first pair (the baseline) measured in the same process, and, on the
kinematic plant, where one run's time goes: resolve() calls (timed around each call in one extra run;
in the compiled loop, the compiled step's own timer; the per-step solve time percentiles, resolve's
own timer, come from the run's series),
kinematics (model.step_kinematics, what the loop calls, at every sample, re-timed), the rest of the control loop (path, CLIK,
integration, bookkeeping), friction (LuGre over the series) and torques (free-floating dynamics).
The machine's load average is printed too: the numbers are only comparable at the same load; the
process CPU time is reported beside the wall time because it is less sensitive to that load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.friction import friction_series  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.parameters.fields import build  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers import stepping  # noqa: E402
from solvers.simulation import FrictionParameters, Scenario, simulate  # noqa: E402
from solvers.simulation.dynamics import orbital_dynamics  # noqa: E402

#: wall-time targets of qp, s, per (plant, control period)
TARGETS_S = {("kinematic", 1e-3): 2.0, ("servo", 1e-2): 3.0}


def full_states(series):
    q = np.column_stack([series["base_position"], series["base_orientation"], series["q"]])
    v = np.column_stack([series["base_velocity"], series["dq"]])
    return q, v


clock = time.process_time  # CPU time: phases stay comparable when other work loads the machine


class TimedResolve:
    """Wraps the stepper's resolve() (every command of the loop) to time whole calls as the control
    loop sees them (CPU s)."""

    def __init__(self):
        self.inner = stepping.resolve
        self.seconds = 0.0
        self.calls = 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        start = clock()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.seconds += clock() - start


def timed_run(model, scenario, resolver):
    """One simulate() with resolve() calls timed from outside: (result, resolve CPU s, total CPU s).

    Samples the compiled loop or the compiled step takes (solvers/simulation/compiled.py,
    solvers/command_step.py) call no Python resolve(): their resolve time is the compiled step's
    own timer (the series' solve_time_us: J^+ x_dot, the lane, the diagnostics), added for every
    sample whose step called no Python resolve()."""
    timer = TimedResolve()
    python_samples = []  # the samples whose step called the Python resolve()
    step = stepping.CommandStepper.step

    def counted(self, *args, **kwargs):
        before = timer.calls
        try:
            return step(self, *args, **kwargs)
        finally:
            if timer.calls > before:
                python_samples.append(self.steps - 1)

    stepping.resolve, stepping.CommandStepper.step = timer, counted
    start = clock()
    try:
        result = simulate(model, scenario, resolver)
        total = clock() - start
    finally:
        stepping.resolve, stepping.CommandStepper.step = timer.inner, step
    compiled_us = np.delete(result.series["solve_time_us"], python_samples).sum()
    return result, timer.seconds + compiled_us * 1e-6, total


def breakdown(model, scenario, result, resolve_s: float, total_s: float) -> dict[str, float]:
    """CPU seconds per phase of one run: resolve() as timed in the run, the other phases re-timed."""
    series = result.series
    q, v = full_states(series)
    start = clock()
    for k in range(len(q)):
        model.step_kinematics(q[k])
    kinematics = clock() - start
    start = clock()
    friction, _ = friction_series(series["dq"], scenario.control_period, scenario.friction,
                                  scenario.stribeck_velocity, substeps=scenario.friction_substeps, seed=scenario.seed)
    friction_s = clock() - start
    start = clock()
    orbital_dynamics(model).joint_torques(q, v, series["ddq"], friction)
    torques = clock() - start
    return {
        "resolve": resolve_s,
        "kinematics": kinematics,
        "friction": friction_s,
        "torques": torques,
        "loop_rest": max(0.0, total_s - resolve_s - kinematics - friction_s - torques),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolvers", nargs="+", default=["pinv", "qp"], help="first one is the baseline")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--control-period", type=float, default=1e-3)
    parser.add_argument("--friction", default="lugre", choices=("lugre", "paper"))
    parser.add_argument("--plants", nargs="+", default=["kinematic"], choices=("kinematic", "servo"),
                        help="plants to run each resolver on (the first pair is the baseline)")
    parser.add_argument("--qp", action="append", type=json.loads, default=[], metavar="JSON",
                        help="also a qp with these QpParameters fields, e.g. '{\"sign_policy\": \"preview\"}' (repeatable)")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    resolvers = [(name, make_resolver(name)) for name in args.resolvers]
    resolvers += [(f"qp{json.dumps(fields)}", make_resolver("qp", build(QpParameters, fields))) for fields in args.qp]

    model = FreeFloatingModel()
    base = Scenario(control_period=args.control_period, friction=FrictionParameters(mode=args.friction))
    print(f"40 s scenario, {base.steps} steps at {1 / base.control_period:g} Hz, {args.friction} friction, "
          f"torques on; {args.repeats} repeats; load average {os.getloadavg()[0]:.2f} (2 cores)")
    report = {"scenario": base.to_dict(), "load_average_start": os.getloadavg(), "runs": {}}
    baseline = None
    for plant in args.plants:
        scenario = base.with_changes(plant=plant)
        warm_up = scenario.with_changes(duration=1.0, window=(0.1, 0.9))
        for name, resolver in resolvers:
            simulate(model, warm_up, resolver)
            walls, cpus, last = [], [], None
            for _ in range(args.repeats):
                cpu_start = time.process_time()
                last = simulate(model, scenario, resolver)
                cpus.append(time.process_time() - cpu_start)
                walls.append(last.summary["wall_time_s"])
            median = statistics.median(walls)
            baseline = baseline or median
            solve = last.series["solve_time_us"]
            entry = {
                "wall_s": {"median": median, "min": min(walls), "max": max(walls), "runs": walls},
                "cpu_s": {"median": statistics.median(cpus), "min": min(cpus), "runs": cpus},
                "ratio_to_baseline": median / baseline,
                "per_step_us": {"median": median / (scenario.steps + 1) * 1e6},
                "solve_time_us": {p: float(np.percentile(solve, q)) for p, q in (("p50", 50), ("p95", 95), ("p99", 99))},
                "statuses": last.summary["statuses"],
            }
            if plant == "kinematic":  # a separate run: the timer costs ~0.3 us/call
                profiled, resolve_s, total_s = timed_run(model, scenario, resolver)
                entry["phases_s"] = breakdown(model, scenario, profiled, resolve_s, total_s)
            report["runs"][f"{plant}/{name}"] = entry
            target = TARGETS_S.get((plant, args.control_period))
            verdict = "" if name != "qp" or target is None else f" (target <= {target:g} s: {'met' if median <= target else 'NOT met'})"
            print(f"{plant:>9} {name:>5}: wall median {median:.2f} s [min {min(walls):.2f}, max {max(walls):.2f}], "
                  f"x{median / baseline:.2f} vs {args.plants[0]} {args.resolvers[0]}, "
                  f"{entry['per_step_us']['median']:.1f} us/step{verdict}")
            print(f"       process CPU time median {entry['cpu_s']['median']:.2f} s [min {entry['cpu_s']['min']:.2f}] "
                  "(less sensitive than wall time to other load on the machine)")
            print(f"       resolve() p50/p95/p99 {entry['solve_time_us']['p50']:.1f}/{entry['solve_time_us']['p95']:.1f}/"
                  f"{entry['solve_time_us']['p99']:.1f} us; statuses {last.summary['statuses']}")
            if "phases_s" in entry:
                print("       phases (CPU s, one extra run): " + ", ".join(f"{k} {v:.2f}" for k, v in entry["phases_s"].items()))
    report["load_average_end"] = os.getloadavg()
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
