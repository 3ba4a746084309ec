"""A 10 Hz resolve loop: a ground station steering the paper arm's end effector with a constant twist.

Every control period (0.1 s, the paper's t_0) it sends the current joint state and the desired
end-effector twist [v; omega] (inertial frame, m/s and rad/s) to ``POST /v1/resolve``, gets the
joint rates theta_dot (rad/s) to command, and integrates them over the period to get the next
joint angles. The loop keeps to a fixed clock (a late answer is counted as an overrun, not
caught up). The base pose is held at the origin for brevity: a real station sends the measured
base pose (``base``) with each request.

    python examples/resolve_loop.py --url http://127.0.0.1:8000 --cycles 100 --resolver qp

Prints one line per cycle and a summary; exits 1 if any cycle got no answer.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time

from stribeck_client import Client, StribeckError

#: The paper's initial joint angles theta_ini (section 4.2), rad.
PAPER_Q0 = [math.radians(a) for a in (-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--api-key", default=None, help="the server's API key, when it has one")
    parser.add_argument("--resolver", default="qp", help="pinv | gpm | qp")
    parser.add_argument("--cycles", type=int, default=100)
    parser.add_argument("--period", type=float, default=0.1, help="control period, s (0.1: 10 Hz)")
    parser.add_argument("--twist", type=float, nargs=6, default=[0.01, 0.0, -0.005, 0.0, 0.0, 0.002],
                        metavar="X", help="desired end-effector twist [vx vy vz wx wy wz], m/s and rad/s, inertial frame")
    args = parser.parse_args(argv)

    q, dq = list(PAPER_Q0), [0.0] * len(PAPER_Q0)
    latencies, statuses, overruns, failures = [], {}, 0, 0
    with Client(args.url, api_key=args.api_key, timeout=2.0) as client:
        start = time.monotonic()
        for k in range(args.cycles):
            sent = time.monotonic()
            try:
                answer = client.resolve(resolver=args.resolver, q=q, dq=dq, twist=args.twist)
            except StribeckError as exc:  # one exception type: HTTP problems and transport errors alike
                failures += 1
                print(f"t={k * args.period:6.1f} s  no answer: {exc}")
                dq = [0.0] * len(q)  # no command this period: the safe choice is to stop
            else:
                latency = time.monotonic() - sent
                latencies.append(latency)
                statuses[answer.status] = statuses.get(answer.status, 0) + 1
                dq = answer.dq
                slow = len(answer.diagnostics.joints_below_stribeck)
                print(f"t={k * args.period:6.1f} s  {answer.status:8s} min|dq|={answer.diagnostics.min_abs_dq:.2e} rad/s  "
                      f"joints below v_s: {slow}  latency {latency * 1e3:6.2f} ms")
            q = [angle + rate * args.period for angle, rate in zip(q, dq)]
            next_tick = start + (k + 1) * args.period
            now = time.monotonic()
            if now > next_tick:
                overruns += 1
            else:
                time.sleep(next_tick - now)

    if latencies:
        ordered = sorted(latencies)
        p95 = ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]
        print(f"{len(latencies)} answers {statuses}; latency median {statistics.median(latencies) * 1e3:.2f} ms, "
              f"p95 {p95 * 1e3:.2f} ms; {overruns} overruns of the {args.period:g} s period; {failures} without answer")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
