"""Benchmark: a 1 kHz ground loop over one WebSocket (/v1/stream) against /v1/resolve, same run.

The loop replays the default qp's own 40 s paper run at 1 kHz (40,001 steps, kinematic plant):
each step sends the run's state, twist, theta_dot_now and window weight and waits for the
answer before sending the next, as a closed control loop does. Reported, all measured in this
run against one local ``stribeck serve`` (127.0.0.1):

* ``stream``: the round trip of one step frame (send -> answer received), p50/p95/p99, and the
  loop's wall time against the 40 s it stands for (faster than real time: <= 40 s);
* ``stream, N steps a frame``: the same steps sent N per frame, per step;
* ``/v1/resolve``: the same steps (the first ``--resolve-steps``) as POSTs on one keep-alive
  connection (httpx), per request;
* ``in-process``: J* + the stepping object (:class:`solvers.stepping.CommandStepper`) on the
  same states, no transport: the difference to ``stream`` is the transport's share.

Targets: stream wall <= 40 s; stream p50 <= 0.5 x the /v1/resolve p50 of the same run.

    .venv/bin/python bench/bench_stream.py [--steps 40001] [--resolve-steps 4000] [--batch 16]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402
from solvers.stepping import CommandStepper, StepSettings  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
STRIBECK = Path(sys.executable).with_name("stribeck")


def replay_steps(result) -> list[dict]:
    s = result.series
    return [{"q": s["q"][k].tolist(), "dq": s["dq_now"][k].tolist(),
             "base": {"position": s["base_position"][k].tolist(), "orientation": s["base_orientation"][k].tolist()},
             "twist": s["twist"][k].tolist(), "window_weight": float(s["window_weight"][k])}
            for k in range(len(s["t"]))]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _server(port: int) -> subprocess.Popen:
    process = subprocess.Popen([str(STRIBECK), "serve", "--port", str(port)], cwd=REPO,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return process
        except httpx.TransportError:
            time.sleep(0.2)
    process.kill()
    raise RuntimeError("server did not start in 60 s")


def stream_round_trips(url: str, opening: dict, steps: list[dict], batch: int) -> tuple[list[float], float, list]:
    """(per-step round trips in us, loop wall time in s, answers) over one session."""
    from websockets.sync.client import connect

    times, answers = [], []
    with connect(url, open_timeout=10, max_size=None, compression=None) as ws:
        ws.send(json.dumps(opening))
        json.loads(ws.recv())
        started = time.perf_counter()
        for start in range(0, len(steps), batch):
            chunk = steps[start:start + batch]
            frame = json.dumps(chunk[0] if batch == 1 else {"steps": chunk})
            sent = time.perf_counter_ns()
            ws.send(frame)
            answer = json.loads(ws.recv())
            times.append((time.perf_counter_ns() - sent) * 1e-3 / len(chunk))
            answers.extend([answer] if batch == 1 else answer["results"])
        wall = time.perf_counter() - started
    return times, wall, answers


def resolve_round_trips(url: str, opening: dict, steps: list[dict]) -> list[float]:
    times = []
    with httpx.Client(base_url=url, timeout=10) as client:
        for step in steps:
            body = json.dumps({**opening, **step})
            sent = time.perf_counter_ns()
            response = client.post("/v1/resolve", content=body, headers={"content-type": "application/json"})
            times.append((time.perf_counter_ns() - sent) * 1e-3)
            assert response.status_code == 200, response.text
    return times


def in_process(model, scenario, steps: list[dict]) -> list[float]:
    stepper = CommandStepper(make_resolver("qp"), StepSettings(scenario.stribeck_velocity, model.limits,
                                                               scenario.control_period), model.dof)
    times = []
    for step in steps:
        q_full = model.configuration(step["q"], step["base"]["position"], step["base"]["orientation"])
        twist, dq_now = np.asarray(step["twist"]), np.asarray(step["dq"])
        start = time.perf_counter_ns()
        stepper.step(model.generalized_jacobian(q_full), twist, step["q"], dq_now, step["window_weight"])
        times.append((time.perf_counter_ns() - start) * 1e-3)
    return times


def percentiles(us: list[float]) -> str:
    p50, p95, p99 = np.percentile(us, [50, 95, 99])
    return f"{p50:.0f} | {p95:.0f} | {p99:.0f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=40_001)
    parser.add_argument("--resolve-steps", type=int, default=4000)
    parser.add_argument("--batch", type=int, default=16)
    args = parser.parse_args(argv)

    model = FreeFloatingModel()
    scenario = Scenario(control_period=1e-3)
    result = simulate(model, scenario, make_resolver("qp"))
    steps = replay_steps(result)[:args.steps]
    opening = {"resolver": "qp", "control_period": scenario.control_period}
    port = _free_port()
    server = _server(port)
    try:
        stream_us, wall, answers = stream_round_trips(f"ws://127.0.0.1:{port}/v1/stream", opening, steps, 1)
        batched_us, batched_wall, _ = stream_round_trips(f"ws://127.0.0.1:{port}/v1/stream", opening, steps,
                                                         args.batch)
        resolve_us = resolve_round_trips(f"http://127.0.0.1:{port}", opening, steps[:args.resolve_steps])
    finally:
        server.terminate()
        server.wait(30)
    local_us = in_process(model, scenario, steps)
    served = np.array([a["dq"] for a in answers])
    difference = float(np.abs(served - result.series["dq_cmd"][:len(served)]).max())
    load = os.getloadavg()[0]
    print(f"default qp, paper path at 1 kHz: {len(steps)} steps; load average {load:.2f} on {os.cpu_count()} cores")
    print("| path | per step p50 us | p95 | p99 | wall s |\n| --- | ---: | ---: | ---: | ---: |")
    print(f"| stream, 1 step a frame | {percentiles(stream_us)} | {wall:.1f} |")
    print(f"| stream, {args.batch} steps a frame | {percentiles(batched_us)} | {batched_wall:.1f} |")
    print(f"| /v1/resolve, keep-alive ({len(resolve_us)} steps) | {percentiles(resolve_us)} | - |")
    print(f"| in-process: J* + stepper | {percentiles(local_us)} | {sum(local_us) * 1e-6:.1f} |")
    ratio = np.median(stream_us) / np.median(resolve_us)
    print(f"target stream wall <= {len(steps) * scenario.control_period:.0f} s (real time): {wall:.1f} s")
    print(f"target stream p50 <= 0.5 x /v1/resolve p50: {ratio:.2f} x")
    print(f"stream commands vs the simulator's: largest difference {difference:.3g} rad/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
