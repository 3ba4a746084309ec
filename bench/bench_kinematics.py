"""Benchmark: the compiled kinematics against their Python references, per call and in the 40 s run.

    .venv/bin/python bench/bench_kinematics.py                    # ~3 min on the 2-core machine
    .venv/bin/python bench/bench_kinematics.py --repeats 5 --calls 4000 --json out.json

Per call (the paper arm, ``--calls`` random states: joint angles, base pose, a twist): each of the
loop's kinematic pieces, compiled (what the product runs) and as its Python reference (the same
maths through Pinocchio's Python API and numpy, what the loop ran before they were compiled):

* ``step_kinematics``: pose, J* and J_bm (eqs. 2-4): ``FreeFloatingModel.step_kinematics`` against
  ``solvers.model.reference_kinematics``;
* ``CLIK twist``: ``solvers._kinematics.commanded_twist`` against
  ``solvers.simulation.trajectory.commanded_twist``;
* ``plant step``: the kinematic plant's [J_bm dq; dq] and integration over 1 ms
  (``_native.momentum_velocity`` + ``FreeFloatingModel.integrate`` against
  ``solvers.model.momentum_velocity`` + ``pin.integrate``);
* ``pink+daqp``: one pink ``solve_ik`` step on the same arm (bench/bench_resolvers.py's peer baseline).

Every call timed alone (``perf_counter_ns``), rows interleaved in ``--rounds`` shuffled rounds, GC
off (bench_resolvers.time_rows): median, p95, p99 (us) and the median ratio to pink+daqp.

The run: the paper's 40 s scenario at 1 kHz (40,001 samples), default qp, kinematic plant, friction
and torques on, ``--repeats`` times each on the product path (the compiled loop,
solvers/simulation/compiled.py), on the Python loop (``simulate(..., compiled=False)``: every step
through ``CommandStepper.step``, the compiled loop's reference) and on the Python loop with the
three pieces above swapped for their references (:func:`python_reference_path`), alternated; and 40,000 pink+daqp steps (the random states, cycled) timed as one loop, as often, in
the same alternation. Reported: wall-time medians (and process CPU time, less sensitive to other
load) and the ratios measured in this run. The machine's load average is printed: it is shared, so
read the ratios.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import time
import types
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_resolvers import BASELINE, markdown, pink_steps, random_states, summarise, time_rows  # noqa: E402

from solvers import _kinematics, _native  # noqa: E402
from solvers.model import FreeFloatingModel, momentum_velocity, reference_kinematics  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.simulation import Scenario, runner, simulate  # noqa: E402
from solvers.simulation.plants.kinematic import KinematicPlant  # noqa: E402
from solvers.simulation.trajectory import commanded_twist  # noqa: E402

PERIOD = 1e-3
PINK_STEPS = 40_000


@contextlib.contextmanager
def python_reference_path(model: FreeFloatingModel):
    """Within it, simulations on ``model`` run the loop's kinematics on the Python references:
    ``model.step_kinematics`` is :func:`~solvers.model.reference_kinematics`, the CLIK twist is
    :func:`~solvers.simulation.trajectory.commanded_twist` and the kinematic plant's step is
    :func:`~solvers.model.momentum_velocity` and ``pin.integrate``. Restored on exit."""

    def step_kinematics(q_full):
        position, rotation, generalized, _, base, _ = reference_kinematics(model, q_full)
        return position, rotation, generalized, base

    def sample(plant, k, dq_cmd, base_jacobian):
        plant._velocity = velocity = momentum_velocity(base_jacobian, dq_cmd)
        return velocity

    def advance(plant, k, dq_cmd, period):
        plant.q_full = pin.integrate(plant.model.model, plant.q_full, plant._velocity * period)
        plant.dq = dq_cmd

    saved = runner._kinematics, KinematicPlant.sample, KinematicPlant.advance
    model.step_kinematics = step_kinematics
    runner._kinematics = types.SimpleNamespace(commanded_twist=commanded_twist)
    KinematicPlant.sample, KinematicPlant.advance = sample, advance
    try:
        yield
    finally:
        del model.step_kinematics  # back to the class attribute
        runner._kinematics, KinematicPlant.sample, KinematicPlant.advance = saved


def call_rows(model: FreeFloatingModel, states) -> tuple[dict, list]:
    """Row name -> fn(state), and the states extended with a CLIK target and a plant velocity."""
    extended = []
    for q_full, q, twist, dq_now in states:
        position, rotation, _, base = model.step_kinematics(q_full)
        desired_position = position + twist[:3] * PERIOD
        desired_rotation = pin.exp3(twist[3:] * PERIOD) @ rotation
        clik = (desired_position, desired_rotation, twist, position, rotation, 1.0)
        extended.append((q_full, q, twist, dq_now, clik, base, momentum_velocity(base, dq_now)))

    def compiled_plant(state):
        velocity = _native.momentum_velocity(state[5], state[3])
        return model.integrate(state[0], velocity, PERIOD)

    def reference_plant(state):
        velocity = momentum_velocity(state[5], state[3])
        return pin.integrate(model.model, state[0], velocity * PERIOD)

    rows = {
        "step_kinematics, compiled": lambda state: model.step_kinematics(state[0]),
        "step_kinematics, Python reference": lambda state: reference_kinematics(model, state[0]),
        "CLIK twist, compiled": lambda state: _kinematics.commanded_twist(*state[4]),
        "CLIK twist, Python reference": lambda state: commanded_twist(*state[4]),
        "plant step, compiled": compiled_plant,
        "plant step, Python reference": reference_plant,
    }
    rows.update(pink_steps(("daqp",)))
    return rows, extended


def timed(fn) -> tuple[float, float]:
    """(wall s, process CPU s) of one call of fn()."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def run_comparison(model: FreeFloatingModel, states, repeats: int) -> dict[str, dict[str, list[float]]]:
    """Wall and CPU seconds of each repeat of: the 40 s run (product path, Python reference
    path) and 40,000 pink+daqp steps, alternated."""
    scenario, resolver = Scenario(control_period=PERIOD), make_resolver("qp")
    pink = pink_steps(("daqp",)).get(BASELINE)
    warm_up = scenario.with_changes(duration=1.0, window=(0.1, 0.9))
    simulate(model, warm_up, resolver)
    simulate(model, warm_up, resolver, compiled=False)
    with python_reference_path(model):
        simulate(model, warm_up, resolver, compiled=False)

    def reference_run():
        with python_reference_path(model):
            simulate(model, scenario, resolver, compiled=False)

    def pink_run():
        for i in range(PINK_STEPS):
            pink(states[i % len(states)])

    runs = {"compiled loop": lambda: simulate(model, scenario, resolver),
            "Python loop": lambda: simulate(model, scenario, resolver, compiled=False),
            "Python loop, Python kinematics": reference_run}
    if pink is not None:
        runs[f"{PINK_STEPS} {BASELINE} steps"] = pink_run
    times = {name: {"wall_s": [], "cpu_s": []} for name in runs}
    for repeat in range(repeats):
        for name, fn in runs.items():
            wall, cpu = timed(fn)
            times[name]["wall_s"].append(wall)
            times[name]["cpu_s"].append(cpu)
        print(f"[run {repeat + 1}/{repeats} done]", file=sys.stderr, flush=True)
    return times


def run_table(times: dict) -> str:
    pink = next((name for name in times if BASELINE in name), None)
    medians = {name: {kind: statistics.median(values) for kind, values in entry.items()} for name, entry in times.items()}
    lines = ["| 40 s at 1 kHz, default qp | wall median s | CPU median s | x compiled loop (wall) | x pink+daqp (wall) |",
             "| --- | ---: | ---: | ---: | ---: |"]
    for name, median in medians.items():
        versus_pink = f"{median['wall_s'] / medians[pink]['wall_s']:.2f}" if pink else "-"
        lines.append(f"| {name} | {median['wall_s']:.2f} | {median['cpu_s']:.2f} | "
                     f"{median['wall_s'] / medians['compiled loop']['wall_s']:.2f} | {versus_pink} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="timed calls per row (default 3000)")
    parser.add_argument("--rounds", type=int, default=6, help="interleaved rounds (default 6)")
    parser.add_argument("--warmup", type=int, default=300, help="untimed calls per row first")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each simulation path and of pink (default 3)")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--json", type=Path, help="also write the figures as JSON here")
    args = parser.parse_args(argv)
    if args.calls < args.rounds or args.calls <= 0:
        parser.error("--calls must be >= --rounds > 0")

    model = FreeFloatingModel()
    rows, states = call_rows(model, random_states(model, args.calls, args.seed))
    load_before = os.getloadavg()
    samples, statuses = time_rows(rows, states, args.rounds, min(args.warmup, len(states)))
    table = summarise(samples, statuses)
    times = run_comparison(model, states, args.repeats)
    load_after = os.getloadavg()
    print(f"paper arm, {len(states)} random states, {args.rounds} interleaved rounds; 40 s runs x {args.repeats}; "
          f"load average {load_before[0]:.2f} -> {load_after[0]:.2f} on {os.cpu_count()} cores")
    print(markdown(table))
    print()
    print(run_table(times))
    if args.json:
        args.json.write_text(json.dumps({"load_average": [load_before, load_after], "rows": table, "runs": times},
                                        indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
