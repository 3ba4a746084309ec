"""A 1 kHz command loop over one WebSocket session (/v1/stream), as a hardware-in-the-loop rig runs it.

Every millisecond it sends the current joint state and the desired end-effector twist [v; omega]
(inertial frame, m/s and rad/s), gets the joint rates theta_dot (rad/s) to command, and
integrates them over the period to get the next joint angles. The session keeps the resolver's
state between steps on the server (the qp's ``preview`` policy plans from it), so these are the
commands the simulator would give for the same states. The loop keeps to a fixed clock: a late
answer is counted as an overrun, not caught up. The base is held at the origin for brevity: a
real rig sends the measured base pose (``base``) with each step.

    python examples/stream_loop.py --url http://127.0.0.1:8000 --cycles 5000 --resolver qp

Prints a line every second and a summary; exits 1 if any step got an error.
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
    parser.add_argument("--sign-policy", default=None, help="the qp's sign_policy (e.g. preview)")
    parser.add_argument("--cycles", type=int, default=5000)
    parser.add_argument("--period", type=float, default=0.001, help="control period, s (0.001: 1 kHz)")
    parser.add_argument("--twist", type=float, nargs=6, default=[0.01, 0.0, -0.005, 0.0, 0.0, 0.002],
                        metavar="X", help="desired end-effector twist [vx vy vz wx wy wz], m/s and rad/s, inertial frame")
    args = parser.parse_args(argv)

    opening = {"resolver": args.resolver, "control_period": args.period}
    if args.sign_policy:
        opening["qp"] = {"sign_policy": args.sign_policy}
    q, dq = list(PAPER_Q0), [0.0] * len(PAPER_Q0)
    latencies, statuses, overruns, errors = [], {}, 0, 0
    with Client(args.url, api_key=args.api_key, timeout=2.0) as client, client.stream(opening) as stream:
        start = time.perf_counter()
        for k in range(args.cycles):
            sent = time.perf_counter()
            try:
                answer = stream.step(q, dq, args.twist)
            except StribeckError as exc:  # an invalid step: the session stays open
                errors += 1
                print(f"t={k * args.period:7.3f} s  error: {exc}")
                dq = [0.0] * len(q)  # no command this period: the safe choice is to stop
            else:
                latencies.append(time.perf_counter() - sent)
                statuses[answer.status] = statuses.get(answer.status, 0) + 1
                dq = answer.dq
            q = [angle + rate * args.period for angle, rate in zip(q, dq)]
            if k % round(1.0 / args.period) == 0 and latencies:
                print(f"t={k * args.period:7.3f} s  step {k}  latency {latencies[-1] * 1e6:7.1f} us")
            next_tick = start + (k + 1) * args.period
            while (now := time.perf_counter()) < next_tick:  # a fixed clock: sleep most of the wait, spin the rest
                if next_tick - now > 2e-4:
                    time.sleep(next_tick - now - 1e-4)
            if now - next_tick > args.period:
                overruns += 1
    if latencies:
        ordered = sorted(latencies)
        p99 = ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))]
        print(f"{len(latencies)} answers {statuses}; latency median {statistics.median(latencies) * 1e6:.0f} us, "
              f"p99 {p99 * 1e6:.0f} us; {overruns} overruns of the {args.period:g} s period; {errors} errors")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
