"""The resolvers on both plants: the README's table of tracking and stick metrics, and the stick plot.

    .venv/bin/python bench/plant_table.py                       # Markdown tables on stdout
    .venv/bin/python bench/plant_table.py --plot docs/img/servo_stick.png
    .venv/bin/python bench/plant_table.py --physics-steps 1e-4 5e-5 2.5e-5 1.25e-5 --periods 0.1

Runs the paper's 40 s scenario (LuGre friction, defaults) with pinv, gpm and qp on the kinematic
and the servo plant at each control period (default 0.1 s and 0.01 s), prints one Markdown table per
period (one column per resolver and plant), and optionally plots commanded against measured
theta_dot for the servo-plant (run, joint) with the longest stuck time. With ``--physics-steps`` it
prints instead the convergence table of docs/servo.md: each resolver on the servo plant at each
physics step (the first period only).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

#: (summary key, row label, reduction over joints, format)
ROWS = (
    ("low_speed_fraction", "fraction below v_s", None, "{:.1%}"),
    ("ee_position_error_rms", "EE position error rms (mm)", None, "{:.2f}", 1e3),
    ("ee_position_error_max", "EE position error max (mm)", None, "{:.2f}", 1e3),
    ("ee_orientation_error_rms", "EE orientation error rms (mrad)", None, "{:.2f}", 1e3),
    ("ee_orientation_error_max", "EE orientation error max (mrad)", None, "{:.2f}", 1e3),
    ("joint_velocity_error_rms", "joint velocity error rms (deg/s)", None, "{:.3f}", float(np.rad2deg(1.0))),
    ("stick_events", "stick events", None, "{:d}"),
    ("stuck_time_s", "stuck time, sum over joints (s)", sum, "{:.1f}"),
    ("peak_motor_torque", "peak motor torque (N m)", None, "{:.1f}"),
    ("motor_torque_total_variation", "motor torque total variation (N m)", None, "{:.4g}"),
    ("torque_saturation_time_s", "torque saturation time, sum (s)", sum, "{:.1f}"),
    ("final_position_error", "final position error (mm)", None, "{:.2f}", 1e3),
)


def cell(summary, row) -> str:
    key, _, reduce, fmt, *scale = row
    value = summary[key]
    value = reduce(value) if reduce else value
    return fmt.format(value * scale[0] if scale else value)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=float, nargs="+", default=[0.1, 0.01])
    parser.add_argument("--resolvers", nargs="+", default=["pinv", "gpm", "qp"])
    parser.add_argument("--plot", type=Path, help="PNG of commanded vs measured theta_dot for the joint that sticks most")
    parser.add_argument("--physics-steps", type=float, nargs="+", metavar="S",
                        help="servo plant only: one row per resolver and physics step (convergence in the step)")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    print(f"load average {os.getloadavg()[0]:.2f}", file=sys.stderr)
    if args.physics_steps:
        return convergence_table(model, args.periods[0], args.resolvers, args.physics_steps)
    worst = None
    for period in args.periods:
        columns = []
        for name in args.resolvers:
            for plant in ("kinematic", "servo"):
                result = simulate(model, Scenario(control_period=period, plant=plant), make_resolver(name))
                columns.append((f"{name} {plant}", result.summary))
                stuck = max(result.summary["stuck_time_s"])
                if plant == "servo" and (worst is None or stuck > worst[0]):
                    worst = (stuck, int(np.argmax(result.summary["stuck_time_s"])), result)
        print(f"\ncontrol period {period:g} s\n")
        print("| metric | " + " | ".join(label for label, _ in columns) + " |")
        print("|---|" + "---:|" * len(columns))
        for row in ROWS:
            print(f"| {row[1]} | " + " | ".join(cell(summary, row) for _, summary in columns) + " |")
    if args.plot and worst is not None:
        plot_stick(worst, args.plot)
    return 0


def convergence_table(model, period: float, resolvers, steps) -> int:
    """One Markdown row per (resolver, physics step) on the servo plant at control period ``period``."""
    print("| resolver, physics step | " + " | ".join(row[1] for row in ROWS) + " |")
    print("|---|" + "---:|" * len(ROWS))
    for name in resolvers:
        for step in steps:
            result = simulate(model, Scenario(control_period=period, plant="servo", physics_step=step), make_resolver(name))
            print(f"| {name}, {step * 1e6:g} us | " + " | ".join(cell(result.summary, row) for row in ROWS) + " |")
    return 0


def plot_stick(worst, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    stuck, joint, result = worst
    series, scenario = result.series, result.scenario
    t, v_s = series["t"], np.rad2deg(scenario.stribeck_velocity)
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    ax.axhspan(-v_s, v_s, color="0.9", label="|theta_dot| < v_s")
    ax.step(t, np.rad2deg(series["dq_cmd"][:, joint]), where="post", lw=1.0, label="commanded theta_dot_cmd")
    ax.plot(t, np.rad2deg(series["dq"][:, joint]), lw=1.0, label="measured theta_dot")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"joint {joint + 1} rate (deg/s)")
    ax.set_title(f"{result.resolver}, servo plant, h = {scenario.control_period:g} s: joint {joint + 1} stuck {stuck:.1f} s")
    ax.legend(loc="upper right", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path} (joint {joint + 1}, {result.resolver}, h = {scenario.control_period:g} s)", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
