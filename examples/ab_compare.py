"""An A/B compare: the same scenario with two (or more) resolvers, their metrics side by side.

By default the compare is queued as a job (``POST /v1/compare/jobs``) and followed until done,
printing its progress, so a long scenario never holds a request open; ``--sync`` asks
``POST /v1/compare`` instead. The answer is the same either way.

    python examples/ab_compare.py --url http://127.0.0.1:8000 --resolvers pinv qp --duration 40

Lower is better for every metric shown. Exits 1 when the compare fails.
"""

from __future__ import annotations

import argparse
import sys

from stribeck_client import Client, StribeckError

#: Metrics of the simulator's summary shown (see docs/simulation.md): name, how a per-joint list
#: is reduced to one number, unit.
METRICS = (
    ("low_speed_fraction", None, "share of joint samples with |dq| < v_s in [t1, t2]"),
    ("low_speed_time_s", sum, "s, summed over the joints"),
    ("sign_changes", sum, "count, summed over the joints"),
    ("velocity_jumps", None, "count"),
    ("peak_joint_acceleration", None, "rad/s^2"),
    ("max_task_residual", None, "m/s, rad/s"),
    ("final_position_error", None, "m"),
    ("wall_time_s", None, "s"),
)


def cell(summary: dict, name: str, reduce) -> str:
    value = summary.get(name)
    if isinstance(value, list) and reduce is not None:
        value = reduce(value)
    return "-" if value is None else format(value, ".4g")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--api-key", default=None)
    parser.add_argument("--resolvers", nargs="+", default=["pinv", "qp"], help="resolvers to compare, in order")
    parser.add_argument("--duration", type=float, default=None, help="scenario duration, s (default: the paper's 40)")
    parser.add_argument("--control-period", type=float, default=None, help="s (default: the paper's 0.1)")
    parser.add_argument("--sync", action="store_true", help="POST /v1/compare instead of a queued job")
    parser.add_argument("--timeout", type=float, default=600.0, help="most seconds to wait for the answer")
    args = parser.parse_args(argv)

    body = {"resolvers": [{"resolver": name} for name in args.resolvers]}
    if args.duration is not None:
        body["duration"] = args.duration
    if args.control_period is not None:
        body["control_period"] = args.control_period
    with Client(args.url, api_key=args.api_key) as client:
        try:
            if args.sync:
                answer = client.compare(body, timeout=args.timeout)
            else:
                job = client.submit_compare(body)
                print(f"queued job {job.id}")
                answer = client.wait_job(job, timeout=args.timeout, poll=0.25,
                                         on_progress=lambda status: print(f"  {status.state} {status.progress:4.0%}"))
        except StribeckError as exc:
            print(f"compare failed: {exc}", file=sys.stderr)
            for error in exc.errors:
                print(f"  {error.field or 'body'}: {error.message}", file=sys.stderr)
            return 1

    scenario = answer.scenario
    print(f"scenario: {scenario['duration']:g} s at {scenario['control_period']:g} s, "
          f"v_s = {scenario['stribeck_velocity']:.3e} rad/s, window {scenario['window']}")
    labels = [result.label for result in answer.results]
    width = max(12, *(len(label) for label in labels))
    print(f"{'metric':24s}" + "".join(f"{label:>{width + 2}s}" for label in labels) + "  unit")
    for name, reduce, unit in METRICS:
        cells = "".join(f"{cell(result.summary, name, reduce):>{width + 2}s}" for result in answer.results)
        print(f"{name:24s}{cells}  {unit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
