"""Sweep throughput: runs per second with 1 and 2 local workers and on a local Ray instance, and
the overhead of each against calling ``simulate()`` directly in a loop over the same runs.

    python bench/bench_sweep.py [--goals 12] [--repeats 3] [--control-period 0.1] [--no-ray]
    python bench/bench_sweep.py --resolve-latency [--requests 300]
    python bench/bench_sweep.py --per-run-costs

The sweep is ``--goals`` random reachable goals x (pinv, gpm, qp) on the paper's 40 s scenario.
Each configuration runs ``--repeats`` times; the table shows medians of the wall time (whole call:
pool or Ray start-up, every run, results back), of the time to the first finished run (start-up),
and of the rate after it (the steady state a long sweep runs at). "cold" rows run each repeat in a
fresh process (its imports done before the clock starts), where the pool's fork server starts
with the sweep and imports the solver stack, as in a ``stribeck sweep`` command or a server's
first sweep; "fork server up" rows run in a process whose fork server is already running (a
server's later sweeps). "sweep" rows go through
``service.sweeps.run_sweep`` with a job store (one SQLite commit per run, as the CLI and the
server do); "engine" rows take the engine's results only. Overhead = time / (direct loop's time /
workers) - 1, overall and after the first run (so 2 workers compare with half the loop's time). Load averages
before and after are printed: the machine may be shared.

``--resolve-latency`` instead starts ``stribeck serve`` on 127.0.0.1 (default settings, a fresh
data directory) and times ``--requests`` sequential ``POST /v1/resolve`` (qp) idle, then while
a sweep it was sent runs (its workers niced, one core left free), and prints p50/p95/p99.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

# The service and solver stack is imported inside the functions, not here: a pool worker
# re-imports the main script (multiprocessing's rule for scripts), so a bench importing the stack at
# its top would time seconds of imports per worker that `stribeck sweep` (whose script imports
# service.cli only) does not pay.


def spec(goals: int, control_period: float):
    from schemas.sweeps import SweepSpec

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


def resolve_latency(requests: int) -> None:
    import subprocess
    import sys

    import httpx
    import numpy as np

    import socket

    with socket.socket() as sock:  # a free port on 127.0.0.1
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with tempfile.TemporaryDirectory() as data:
        env = {**os.environ, "STRIBECK_DATA_DIR": data}
        server = subprocess.Popen([str(Path(sys.executable).with_name("stribeck")), "serve", "--port", str(port)],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            url = f"http://127.0.0.1:{port}"
            with httpx.Client(base_url=url, timeout=60) as client:
                for _ in range(600):
                    try:
                        if client.get("/readyz").status_code == 200:
                            break
                    except httpx.TransportError:
                        pass
                    time.sleep(0.2)
                # The paper's initial pose, slow joints, a small twist (rad, rad/s, m/s and rad/s).
                body = {"resolver": "qp", "q": [-0.8727, -2.9671, 2.618, -1.0472, 2.2689, 2.9671, 0.0],
                        "dq": [0.002, -0.001, 0.0015, 0.0005, -0.002, 0.001, 0.0],
                        "twist": [0.01, -0.005, 0.002, 0.001, 0.0, -0.002]}

                def sample(label):
                    times = []
                    for _ in range(requests):
                        started = time.perf_counter()
                        assert client.post("/v1/resolve", json=body).status_code == 200
                        times.append((time.perf_counter() - started) * 1e3)
                    p50, p95, p99 = np.percentile(times, [50, 95, 99])
                    print(f"| {label} | {p50:.2f} | {p95:.2f} | {p99:.2f} | {os.getloadavg()[0]:.1f} |")

                print("| /v1/resolve (qp), sequential | p50 (ms) | p95 (ms) | p99 (ms) | load (1 min) |")
                print("|---|---:|---:|---:|---:|")
                sample("idle server")
                created = client.post("/v1/sweeps", json=spec(200, 0.1).model_dump(mode="json"))
                assert created.status_code == 202, created.text
                location = created.headers["location"]
                while client.get(location).json()["runs_done"] < 1:
                    time.sleep(0.2)
                sample("while a sweep runs")
                status = client.get(location).json()
                client.delete(location)
                print(f"sweep: {status['state']}, {status['runs_done']} of {status['runs_total']} runs done meanwhile")
        finally:
            server.terminate()
            server.wait(60)


def cold_local(args) -> None:
    """One local-engine sweep in this fresh process (``--cold-local W``): the fork server starts
    with it, as in a ``stribeck sweep`` command or a server's first sweep. Prints its timings."""
    import json

    from service.robots import RobotRegistry
    from service.sweep_engines import LocalEngine
    from service.sweeps import plan_for

    plan = plan_for(spec(args.goals, args.control_period), RobotRegistry("paper_arm").get)
    indices = list(range(plan.runs_total))

    def go(done):
        for batch in LocalEngine(args.cold_local).run(plan, indices):
            for _ in batch:
                done()

    print(json.dumps(timed(go, 1)))


def cold_local_in_subprocesses(args, workers: int) -> tuple[float, float, float]:
    """Median over ``--repeats`` fresh processes of :func:`cold_local` (imports done before timing)."""
    import json
    import subprocess
    import sys

    command = [sys.executable, __file__, "--cold-local", str(workers), "--goals", str(args.goals),
               "--control-period", str(args.control_period)]
    samples = [json.loads(subprocess.run(command, check=True, capture_output=True, text=True).stdout.splitlines()[-1])
               for _ in range(args.repeats)]
    return tuple(statistics.median(sample[k] for sample in samples) for k in range(3))


def per_run_costs(runs: int = 50) -> None:
    """What a sweep adds per run besides the simulation: a result's pickle round trip (worker ->
    driver) and the store's commit of one row (one transaction per batch of one run)."""
    import pickle

    from service.job_store import JobStore
    from service.robots import RobotRegistry
    from service.sweeps import KIND, plan_for, to_row
    from solvers.sweep import PlanWorker

    the_spec = spec(runs, 0.1)
    plan = plan_for(the_spec, RobotRegistry("paper_arm").get)
    result = PlanWorker(plan).run_one(0)
    pickling, commits = [], []
    with tempfile.TemporaryDirectory() as directory:
        store = JobStore(Path(directory) / "jobs.sqlite")
        job = store.create(KIND, the_spec.model_dump(mode="json"), plan.runs_total)
        for i in range(runs):
            started = time.perf_counter()
            blob = pickle.dumps([{**result, "run_index": i}])
            pickle.loads(blob)
            pickling.append(time.perf_counter() - started)
            started = time.perf_counter()
            store.add_rows(job.id, [(i, to_row({**result, "run_index": i}, "paper_arm"))])
            commits.append(time.perf_counter() - started)
    print(f"per run: result pickle round trip {statistics.median(pickling) * 1e3:.2f} ms ({len(blob)} bytes), "
          f"store commit of one row {statistics.median(commits) * 1e3:.2f} ms median, {max(commits) * 1e3:.2f} ms max "
          f"(medians of {runs}); load {os.getloadavg()[0]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--goals", type=int, default=12)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--resolve-latency", action="store_true", help="time /v1/resolve beside a running sweep")
    parser.add_argument("--requests", type=int, default=300)
    parser.add_argument("--per-run-costs", action="store_true", help="time a result's pickling and a row's commit")
    parser.add_argument("--cold-local", type=int, metavar="W", help=argparse.SUPPRESS)  # one cold sweep (internal)
    args = parser.parse_args()
    if args.per_run_costs:
        per_run_costs()
        return
    if args.resolve_latency:
        resolve_latency(args.requests)
        return
    if args.cold_local:
        cold_local(args)
        return
    from service.job_store import JobStore
    from service.robots import RobotRegistry
    from service.sweep_engines import LocalEngine, RayEngine
    from service.sweeps import KIND, plan_for, run_sweep
    from solvers.sweep import PlanWorker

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
        results.append((f"local engine, {workers} worker(s), cold (fresh process: the fork server starts)", workers,
                        cold_local_in_subprocesses(args, workers)))
    for _ in LocalEngine(1).run(plan, indices[:1]):  # start this process's fork server
        pass
    for workers in (1, 2):
        results.append((f"local engine, {workers} worker(s), fork server up", workers,
                        timed(engine_only(LocalEngine(workers)), args.repeats)))
        results.append((f"local sweep (store), {workers} worker(s), fork server up", workers,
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
    one_worker_rate = results[3][2][2]  # local engine, 1 worker, fork server up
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
