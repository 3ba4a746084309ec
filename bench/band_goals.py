"""Other manoeuvres than the paper's: seeded random reachable goals, each resolver against the floor.

Each goal is the end-effector pose of the arm at theta_ini + offset (offset uniform in
+-OFFSET rad per joint, seeded; base at its initial pose), written as the scenario's
``target_pose``; everything else is the paper scenario. For each goal the script runs pinv and
the given qp configurations and prints ``low_speed_fraction`` with that run's
``band_free_infeasible_fraction`` and ``low_speed_fraction_floor`` (summary fields), then the
median and worst of (qp - floor) over the goals.

    python bench/band_goals.py [--goals 20] [--control-period 0.1] [--offset 0.5] [--speed-limit RAD_S] [--qp JSON ...] [--slew-floor]

``--qp`` takes QpParameters fields as JSON (repeatable; default: the default qp). ``--slew-floor``
also puts, beside each qp run with a ``max_acceleration``, the whole-path estimate of
bench/slew_floor.py on that run's own states (the least share below v_s a motion keeping those
states, moving along ker J at that acceleration, could reach, as bench/band_preview.py computes it; the speed bounds are
the run's joint limits' box, the robot's 10 deg/s and its position limits) and prints a Markdown
table per such configuration: pinv, qp, the pointwise floors, the slew floor, qp - slew floor and
slew floor - band_free_infeasible_fraction, then how many goals are within 3 pp of each. Exit 0.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.slew_floor import run_with_slew_floor  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.parameters.fields import build  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

#: Largest joint offset from theta_ini, rad (the paper's manoeuvre moves joints by up to ~1 rad).
OFFSET = 0.5
#: How far above a floor counts as "within" it: 3 percentage points (the product requirement).
WITHIN = 0.03


def goal_pose(model: FreeFloatingModel, scenario: Scenario, offset: np.ndarray) -> tuple[float, ...]:
    """``target_pose`` [x, y, z, roll, pitch, yaw] (rpy: R = Rz Ry Rx) of the arm at q0 + offset."""
    q = model.configuration(np.asarray(scenario.q0) + offset, scenario.base_position, scenario.base_orientation)
    pose = model.kinematics(q)
    yaw, pitch, roll = Rotation.from_matrix(pose.ee_rotation).as_euler("ZYX")
    return (*(float(v) for v in pose.ee_position), float(roll), float(pitch), float(yaw))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--offset", type=float, default=OFFSET)
    parser.add_argument("--qp", action="append", type=json.loads, help="QpParameters fields as JSON")
    parser.add_argument("--speed-limit", type=float, default=float(np.deg2rad(10.0)),
                        help="joint speed limit of the band-free floor, rad/s (default 10 deg/s)")
    parser.add_argument("--slew-floor", action="store_true",
                        help="also the whole-path slew-limited floor of each qp run with a max_acceleration")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    base = Scenario(control_period=args.control_period)
    configs = args.qp or [{}]
    parameters = [build(QpParameters, c) for c in configs]
    slewed = [args.slew_floor and p.max_acceleration is not None for p in parameters]
    rows, slews = [], []
    print("goal | pinv | " + " | ".join(f"qp{i}" for i in range(len(configs))) + " | floor (pairs) | infeasible (samples)")
    for seed in range(args.goals):
        offset = np.random.default_rng(seed).uniform(-args.offset, args.offset, model.dof)
        scenario = base.with_changes(target_pose=goal_pose(model, base, offset))
        pinv = simulate(model, scenario, make_resolver("pinv"), band_limit=args.speed_limit).summary
        qps, leasts = [], []
        for p, slew in zip(parameters, slewed):
            if slew:
                result, least = run_with_slew_floor(model, scenario, p, band_limit=args.speed_limit)
            else:
                result, least = simulate(model, scenario, make_resolver("qp", p), band_limit=args.speed_limit), None
            qps.append(result.summary)
            leasts.append(least)
        floor = max(s["low_speed_fraction_floor"] for s in [pinv, *qps])
        rows.append((pinv, qps))
        slews.append(leasts)
        print(f"{seed:4d} | {pinv['low_speed_fraction']:.2%} | "
              + " | ".join(f"{s['low_speed_fraction']:.2%} (floor {s['low_speed_fraction_floor']:.2%}, "
                           f"inf {s['band_free_infeasible_fraction']:.1%}, jumps {s['velocity_jumps']})" for s in qps)
              + f" | {floor:.2%}", flush=True)
    for i, config in enumerate(configs):
        gaps = [qps[i]["low_speed_fraction"] - qps[i]["band_free_infeasible_fraction"] for _, qps in rows]
        floor_gaps = [qps[i]["low_speed_fraction"] - qps[i]["low_speed_fraction_floor"] for _, qps in rows]
        worse = sum(qps[i]["low_speed_fraction"] > pinv["low_speed_fraction"] for pinv, qps in rows)
        print(f"qp{i} {json.dumps(config)}: vs band_free_infeasible_fraction median {statistics.median(gaps):+.2%} "
              f"worst {max(gaps):+.2%}; vs low_speed_fraction_floor median {statistics.median(floor_gaps):+.2%} "
              f"worst {max(floor_gaps):+.2%}; worse than pinv on {worse} of {len(rows)}")
    for i, config in enumerate(configs):
        if slewed[i]:
            print_slew_table(i, config, parameters[i], rows, [leasts[i] for leasts in slews])
    return 0


def print_slew_table(i: int, config: dict, parameters: QpParameters, rows, leasts) -> None:
    """qp``i`` against its runs' slew-limited floors (Markdown), and the counts within 3 pp."""
    print(f"\nqp{i} {json.dumps(config)} (max_acceleration {parameters.max_acceleration:g} rad/s²): "
          "against the whole-path slew-limited floor (an estimate)")
    print("| goal | pinv | qp | band_free_infeasible_fraction | low_speed_fraction_floor | slew-limited floor | "
          "qp − slew floor | slew floor − infeasible |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    gaps, forced, misses, forced_misses = [], 0, 0, 0
    for seed, ((pinv, qps), least) in enumerate(zip(rows, leasts)):
        s = qps[i]
        qp, infeasible = s["low_speed_fraction"], s["band_free_infeasible_fraction"]
        if least < 0.0:  # some step's task needs more than the box allows: no path to estimate along
            print(f"| {seed} | {pinv['low_speed_fraction']:.2%} | {qp:.2%} | {infeasible:.2%} | "
                  f"{s['low_speed_fraction_floor']:.2%} | no path within the limits | – | – |")
            continue
        gaps.append(qp - least)
        above = least - infeasible > WITHIN
        forced += above
        if qp - infeasible > WITHIN:
            misses += 1
            forced_misses += above
        print(f"| {seed} | {pinv['low_speed_fraction']:.2%} | {qp:.2%} | {infeasible:.2%} | "
              f"{s['low_speed_fraction_floor']:.2%} | {least:.2%} | {qp - least:+.2%} | {least - infeasible:+.2%} |")
    within = sum(gap <= WITHIN for gap in gaps)
    print(f"qp − slew floor: median {statistics.median(gaps):+.2%}, worst {max(gaps):+.2%}; qp within "
          f"{WITHIN * 100:g} pp of the slew floor on {within} of {len(gaps)}; slew floor more than {WITHIN * 100:g} pp above "
          f"band_free_infeasible_fraction on {forced} of {len(gaps)} (on {forced_misses} of the {misses} goals "
          f"where qp is more than {WITHIN * 100:g} pp above it)")


if __name__ == "__main__":
    raise SystemExit(main())
