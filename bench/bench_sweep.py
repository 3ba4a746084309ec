"""Sweep throughput: runs per second with 1 and 2 local workers and on a local Ray instance, and
the overhead of each against calling ``simulate()`` directly in a loop over the same runs.

    python bench/bench_sweep.py [--goals 12] [--repeats 3] [--control-period 0.1] [--no-ray]

The sweep is ``--goals`` random reachable goals x (pinv, gpm, qp) on the paper's 40 s scenario.
Each configuration runs ``--repeats`` times; the table shows the median wall time (whole call:
pool or Ray start-up, every run, results back) and runs/s. "sweep" rows go through
``service.sweeps.run_sweep`` with a job store (one SQLite commit per run, as the CLI and the
server do); "engine" rows take the engine's results only. Overhead = wall / direct loop - 1 with
the same number of workers (so 2 workers compare with half the loop's time). Load averages
before and after are printed: the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from schemas.sweeps import SweepSpec
from service.job_store import JobStore
from service.robots import RobotRegistry
from service.sweep_engines import LocalEngine, RayEngine
from service.sweeps import KIND, plan_for, run_sweep
from solvers.sweep import PlanWorker


def spec(goals: int, control_period: float) -> SweepSpec:
    return SweepSpec.model_validate({
        "variants": [{"resolver": "pinv"}, {"resolver": "gpm"}, {"resolver": "qp"}],
        "scenario": {"control_period": control_period},
        "random": {"count": goals, "seed": 1, "goal_offset": 0.3},
    })


def timed(function, repeats: int) -> float:
    walls = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        walls.append(time.perf_counter() - started)
    return statistics.median(walls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--goals", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--no-ray", action="store_true")
    args = parser.parse_args()

    the_spec = spec(args.goals, args.control_period)
    plan = plan_for(the_spec, RobotRegistry("paper_arm").get)
    indices = list(range(plan.runs_total))
    print(f"load average before: {os.getloadavg()}; cores: {os.cpu_count()}; runs: {plan.runs_total} "
          f"(40 s at {1 / args.control_period:g} Hz); repeats: {args.repeats}")

    worker = PlanWorker(plan)  # the model built once, as a pool worker does
    from solvers.simulation import simulate

    runs = [plan.run(i, worker.model) for i in indices]
    resolvers = [worker.resolver(run.variant) for run in runs]

    def direct():
        for run, resolver in zip(runs, resolvers):
            simulate(worker.model, run.scenario, resolver)

    def engine_only(engine):
        return lambda: sum(len(batch) for batch in engine.run(plan, indices))

    def through_store(engine):
        def go():
            with tempfile.TemporaryDirectory() as directory:
                store = JobStore(Path(directory) / "jobs.sqlite")
                job = store.create(KIND, the_spec.model_dump(mode="json"), plan.runs_total)
                run_sweep(store, job.id, plan, engine, robot="paper_arm")
        return go

    results = [("direct simulate() loop", 1, timed(direct, args.repeats))]
    for workers in (1, 2):
        results.append((f"local engine, {workers} worker(s)", workers, timed(engine_only(LocalEngine(workers)), args.repeats)))
        results.append((f"local sweep (store), {workers} worker(s)", workers,
                        timed(through_store(LocalEngine(workers)), args.repeats)))
    if not args.no_ray:
        import ray

        results.append(("ray engine, 2 workers, cold (ray.init inside)", 2, timed(engine_only(RayEngine(2)), args.repeats)))
        os.environ.setdefault("RAY_raylet_start_wait_time_s", "60")
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        try:
            results.append(("ray engine, 2 workers, warm instance", 2, timed(engine_only(RayEngine(2)), args.repeats)))
            results.append(("ray sweep (store), 2 workers, warm", 2, timed(through_store(RayEngine(2)), args.repeats)))
        finally:
            ray.shutdown()

    loop = results[0][2]
    print(f"load average after: {os.getloadavg()}")
    print("| configuration | median wall (s) | runs/s | speed-up vs 1 local worker | overhead vs loop / workers |")
    print("|---|---:|---:|---:|---:|")
    one_worker = results[1][2]
    for name, workers, wall in results:
        speedup = one_worker / wall if "worker" in name or "workers" in name else float("nan")
        overhead = wall / (loop / workers) - 1.0
        print(f"| {name} | {wall:.2f} | {plan.runs_total / wall:.2f} | {speedup:.2f} | {overhead:+.1%} |")


if __name__ == "__main__":
    main()
