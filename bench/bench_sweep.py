"""Sweep throughput: runs per second with 1 and 2 local workers and on a local Ray instance, and
the overhead of each against calling ``simulate()`` directly in a loop over the same runs.

    python bench/bench_sweep.py [--goals 12] [--repeats 3] [--control-period 0.1] [--no-ray]

The sweep is ``--goals`` random reachable goals x (pinv, gpm, qp) on the paper's 40 s scenario.
Each configuration runs ``--repeats`` times; the table shows medians of the wall time (whole call:
pool or Ray start-up, every run, results back), of the time to the first finished run (start-up),
and of the rate after it (the steady state a long sweep runs at). "sweep" rows go through
``service.sweeps.run_sweep`` with a job store (one SQLite commit per run, as the CLI and the
server do); "engine" rows take the engine's results only. Overhead = time / (direct loop's time /
workers) - 1, overall and after the first run (so 2 workers compare with half the loop's time). Load averages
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


def timed(function, repeats: int) -> tuple[float, float, float]:
    """Median over ``repeats`` of (wall time, time to the first finished run, runs/s after it).

    ``function(done)`` calls ``done()`` once per finished run; the rate after the first run leaves
    out start-up (pool or Ray workers importing and building their model), which a long sweep
    amortises."""
    walls, firsts, rates = [], [], []
    for _ in range(repeats):
        stamps = []
        started = time.perf_counter()
        function(lambda: stamps.append(time.perf_counter() - started))
        walls.append(time.perf_counter() - started)
        firsts.append(stamps[0])
        rates.append((len(stamps) - 1) / (stamps[-1] - stamps[0]))
    return statistics.median(walls), statistics.median(firsts), statistics.median(rates)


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

    def direct(done):
        for run, resolver in zip(runs, resolvers):
            simulate(worker.model, run.scenario, resolver)
            done()

    def engine_only(engine):
        def go(done):
            for batch in engine.run(plan, indices):
                for _ in batch:
                    done()
        return go

    def through_store(engine):
        def go(done):
            with tempfile.TemporaryDirectory() as directory:
                store = JobStore(Path(directory) / "jobs.sqlite")
                job = store.create(KIND, the_spec.model_dump(mode="json"), plan.runs_total)
                # progress: once before the first run (0 done), then once per committed run
                run_sweep(store, job.id, plan, engine, robot="paper_arm",
                          progress=lambda finished, total: finished and done())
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

    loop_wall, _, loop_rate = results[0][2]
    one_worker_rate = results[1][2][2]
    print(f"load average after: {os.getloadavg()}")
    print("| configuration | wall (s) | first run done (s) | runs/s overall | runs/s after the first | "
          "vs 1 local worker | overhead vs loop / workers, overall | after the first |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, workers, (wall, first, rate) in results:
        print(f"| {name} | {wall:.2f} | {first:.2f} | {plan.runs_total / wall:.2f} | {rate:.2f} | "
              f"{rate / one_worker_rate:.2f}x | {wall / (loop_wall / workers) - 1.0:+.1%} | "
              f"{(loop_rate * workers) / rate - 1.0:+.1%} |")


if __name__ == "__main__":
    main()
