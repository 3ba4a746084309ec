"""Benchmark: per-entry cost of POST /v1/resolve/batch against batch size, and against in-process steps.

The entries are consecutive steps of the default qp's own 40 s paper run at 10 Hz (state, twist,
theta_dot_now, window weight, ``control_period``), the same for every size. Sizes are measured
interleaved over ``--rounds`` rounds against one local ``stribeck serve`` (127.0.0.1, one
keep-alive httpx connection, each request waited for before the next). Reported, all from this run:

* per batch size: the round trip of one batch (p50), and per entry (p50 / size);
* in-process: the same entries as J* + the stepping object (:class:`solvers.stepping.CommandStepper`,
  what every entry of a batch runs), summed over 64 entries.

Target: a batch of 64 entries costs <= 1.5x 64 in-process steps.

    .venv/bin/python bench/bench_batch.py [--sizes 1 8 64 256] [--rounds 5] [--requests 40]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_stream import _free_port, _server, replay_steps  # noqa: E402

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402
from solvers.stepping import CommandStepper, StepSettings  # noqa: E402

IN_PROCESS_ENTRIES = 64


def batch_bodies(steps: list[dict], sizes: list[int], period: float) -> dict[int, bytes]:
    entries = [{"resolver": "qp", "control_period": period, **step} for step in steps]
    return {size: json.dumps({"requests": entries[:size]}).encode() for size in sizes}


def round_trips(url: str, bodies: dict[int, bytes], rounds: int, requests: int) -> dict[int, list[float]]:
    """Round trip (us) of every batch request, per size."""
    times: dict[int, list[float]] = {size: [] for size in bodies}
    with httpx.Client(base_url=url, timeout=30, headers={"content-type": "application/json"}) as client:
        for body in bodies.values():  # warm-up
            client.post("/v1/resolve/batch", content=body).raise_for_status()
        for _ in range(rounds):
            for size, body in bodies.items():
                for _ in range(requests):
                    started = time.perf_counter_ns()
                    response = client.post("/v1/resolve/batch", content=body)
                    times[size].append((time.perf_counter_ns() - started) * 1e-3)
                    assert response.status_code == 200, response.text
    return times


def in_process_us(model, scenario, steps: list[dict], rounds: int) -> float:
    """Median over rounds of the summed J* + stepper cost of the first 64 entries (us), each
    entry stepped by a stepper without history, as a batch entry is."""
    resolver = make_resolver("qp")
    settings = StepSettings(scenario.stribeck_velocity, model.limits, scenario.control_period)
    states = []
    for step in steps[:IN_PROCESS_ENTRIES]:
        q_full = model.configuration(step["q"], step["base"]["position"], step["base"]["orientation"])
        states.append((q_full, np.asarray(step["twist"]), step["q"], np.asarray(step["dq"]), step["window_weight"]))
    totals = []
    for _ in range(rounds * 4):
        started = time.perf_counter_ns()
        for q_full, twist, q, dq_now, weight in states:
            stepper = CommandStepper(resolver, settings, model.dof, history=False)
            stepper.step(model.generalized_jacobian(q_full), twist, q, dq_now, weight)
        totals.append((time.perf_counter_ns() - started) * 1e-3)
    return float(np.median(totals))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64, 256])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--requests", type=int, default=40, help="requests per size per round")
    args = parser.parse_args(argv)
    load_at_start = os.getloadavg()[0]  # the machine's other work: the table is only as quiet as the machine

    model = FreeFloatingModel()
    scenario = Scenario(control_period=0.1)
    result = simulate(model, scenario, make_resolver("qp"))
    steps = replay_steps(result)[:max(max(args.sizes), IN_PROCESS_ENTRIES)]
    bodies = batch_bodies(steps, args.sizes, scenario.control_period)
    port = _free_port()
    server = _server(port)
    try:
        times = round_trips(f"http://127.0.0.1:{port}", bodies, args.rounds, args.requests)
    finally:
        server.terminate()
        server.wait(30)
    local = in_process_us(model, scenario, steps, args.rounds)
    print(f"default qp, paper path at 10 Hz; load average {load_at_start:.2f} at the start, "
          f"{os.getloadavg()[0]:.2f} at the end, on {os.cpu_count()} cores")
    print("| entries | batch p50 us | batch p99 us | per entry p50 us |\n| ---: | ---: | ---: | ---: |")
    for size, values in times.items():
        p50, p99 = np.percentile(values, [50, 99])
        print(f"| {size} | {p50:.0f} | {p99:.0f} | {p50 / size:.1f} |")
    print(f"| in-process, {IN_PROCESS_ENTRIES} entries (J* + stepper) | {local:.0f} | - | {local / IN_PROCESS_ENTRIES:.1f} |")
    if IN_PROCESS_ENTRIES in times:
        ratio = float(np.median(times[IN_PROCESS_ENTRIES])) / local
        print(f"target batch of {IN_PROCESS_ENTRIES} <= 1.5 x {IN_PROCESS_ENTRIES} in-process steps: {ratio:.2f} x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
