"""What the planner reaches: the paper path on both plants, the 20 seeded goals, beside the floors.

    python bench/plan_table.py [--control-period 0.1] [--goals 20] [--no-paper] [--no-servo] [--no-torque-bounds]

Paper scenario (h = 0.1 s, a_max = 0.05 rad/s^2, the robot's limits): pinv, the default qp and the
plan (``solvers.planning.plan_manoeuvre``, default search), kinematic plant: share below v_s,
velocity jumps, the largest |delta theta_dot| / h over **every** step (the window's ramps
included; the summary's ``peak_joint_acceleration`` counts the window's steps only), peak |tau|
and torque variation (and their ratio to pinv's), final errors; beside them the slew-limited
estimate of bench/slew_floor.py on the default qp's own states (a floor for those states only).
Servo plant: the default qp and the qp following the plan (``sign_policy: plan``) in the same run.
Then bench/band_goals.py's 20 seeded reachable goals: pinv, qp, plan on each, whether the plan is
within the torque targets (peak and variation <= 3x pinv's) and not worse than the qp below v_s,
and the medians. Markdown; numbers are the simulator's summaries.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.band_goals import OFFSET, goal_pose  # noqa: E402
from bench.slew_floor import run_with_slew_floor  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.planning import SearchSettings, plan_manoeuvre  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

FOLLOWER = QpParameters(sign_policy="plan")


def _row(label: str, result, pinv, commands=None) -> str:
    s, p, h = result.summary, pinv.summary, result.scenario.control_period
    commands = result.series["dq_cmd"] if commands is None else commands
    change = float(np.abs(np.diff(commands, axis=0)).max() / h)
    peak, variation = max(s["peak_tau"]), sum(s["torque_total_variation"])
    return (f"| {label} | {s['low_speed_fraction']:.2%} | {s['velocity_jumps']} | {change:.4f} | {peak:.1f} "
            f"({peak / max(p['peak_tau']):.2f}x) | {variation:.0f} ({variation / sum(p['torque_total_variation']):.2f}x) | "
            f"{s['final_position_error']:.2e} m / {s['final_orientation_error']:.2e} rad |")


def paper(model, period: float) -> tuple[object, float]:
    """The paper path, kinematic plant; returns the plan and its wall time."""
    scenario = Scenario(control_period=period)
    pinv = simulate(model, scenario, make_resolver("pinv"))
    qp, slew_floor = run_with_slew_floor(model, scenario, QpParameters())
    started = time.perf_counter()
    plan = plan_manoeuvre(model, scenario)
    wall = time.perf_counter() - started
    run = simulate(model, scenario, make_resolver("qp", FOLLOWER), plan=plan)
    print(f"\npaper scenario, h = {period:g} s, kinematic plant (max |delta dq| / h over every step, ramps included)")
    print("| run | below v_s | jumps | max abs(Δθ̇)/h (rad/s²) | peak abs(τ) (N·m) | Σ torque variation (N·m) | final errors |")
    print("|---|---:|---:|---:|---:|---:|---|")
    for label, result in (("pinv", pinv), ("qp (default)", qp), ("plan", run)):
        print(_row(label, result, pinv))
    print(f"\nslew-limited estimate on the default qp's own states (bench/slew_floor.py): {slew_floor:.2%}; "
          f"low_speed_fraction_floor of the qp's run {qp.summary['low_speed_fraction_floor']:.2%}, of the plan's "
          f"{run.summary['low_speed_fraction_floor']:.2%} (each for its own run's states only); plan {wall:.1f} s, "
          f"passes {[(r.price, round(r.low_speed_fraction, 5), r.within_bounds) for r in plan.search.passes]}")
    return plan, wall


def servo(model, period: float, plan) -> None:
    scenario = Scenario(control_period=period, plant="servo")
    qp = simulate(model, scenario, make_resolver("qp")).summary
    followed = simulate(model, scenario, make_resolver("qp", FOLLOWER), plan=plan).summary
    print(f"\nservo plant, h = {period:g} s: default qp {qp['low_speed_fraction']:.2%} below v_s "
          f"({qp['stick_events']} stick events); following the plan {followed['low_speed_fraction']:.2%} "
          f"({followed['stick_events']} stick events), {followed['low_speed_fraction'] / qp['low_speed_fraction']:.2f}x "
          f"the qp's; final position error {followed['final_position_error']:.2e} m")


def goals(model, period: float, count: int, settings: SearchSettings) -> None:
    base = Scenario(control_period=period)
    print(f"\n{count} seeded goals (bench/band_goals.py: offsets +-{OFFSET} rad), h = {period:g} s")
    print("| goal | pinv below v_s | qp below v_s | plan below v_s | plan peak abs(τ) / pinv's | "
          "plan Σ variation / pinv's | qp peak / variation ratios | plan time (s) | passes | plan ≤ qp | torque targets |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
    plans, qps, misses = [], [], []
    for seed in range(count):
        offset = np.random.default_rng(seed).uniform(-OFFSET, OFFSET, model.dof)
        scenario = base.with_changes(target_pose=goal_pose(model, base, offset))
        pinv, qp = (simulate(model, scenario, make_resolver(name)).summary for name in ("pinv", "qp"))
        started = time.perf_counter()
        plan = plan_manoeuvre(model, scenario, settings=settings)
        wall = time.perf_counter() - started
        s = plan.summary
        ratios = [max(x["peak_tau"]) / max(pinv["peak_tau"]) for x in (s, qp)]
        variations = [sum(x["torque_total_variation"]) / sum(pinv["torque_total_variation"]) for x in (s, qp)]
        better = s["low_speed_fraction"] <= qp["low_speed_fraction"]
        torque = ratios[0] <= 3.0 + 1e-9 and variations[0] <= 3.0 + 1e-9
        plans.append(s["low_speed_fraction"])
        qps.append(qp["low_speed_fraction"])
        misses += [] if better and torque and s["velocity_jumps"] == 0 else [seed]
        print(f"| {seed} | {pinv['low_speed_fraction']:.2%} | {qp['low_speed_fraction']:.2%} | "
              f"{s['low_speed_fraction']:.2%} | {ratios[0]:.2f} | {variations[0]:.2f} | {ratios[1]:.2f} / "
              f"{variations[1]:.2f} | {wall:.1f} | {len(plan.search.passes)} | {'yes' if better else 'NO'} | "
              f"{'met' if torque else 'NOT met'} |", flush=True)
    print(f"\nmedian below v_s: plan {statistics.median(plans):.2%}, qp {statistics.median(qps):.2%} "
          f"(ratio {statistics.median(plans) / statistics.median(qps):.2f}); goals missing a target: {misses or 'none'}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--no-paper", action="store_true")
    parser.add_argument("--no-servo", action="store_true")
    parser.add_argument("--no-torque-bounds", action="store_true", help="goals: plan without torque bounds (one pass)")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    if not args.no_paper:
        plan, _ = paper(model, args.control_period)
        if not args.no_servo:
            servo(model, args.control_period, plan)
    if args.goals:
        goals(model, args.control_period, args.goals,
              SearchSettings(torque_ratio=None) if args.no_torque_bounds else SearchSettings())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
