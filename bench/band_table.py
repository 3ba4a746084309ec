"""The README's band table: pinv, gpm, the keep-signs qp, the band-free qp, its preview and task-relaxation variants and the floor, at two periods.

    python bench/band_table.py [--periods 0.1 0.001] [--plant kinematic|servo] [--figure docs/img/qp_band_velocities.png]
        [--preview-figure docs/img/qp_preview_velocities.png]

Runs the paper scenario with each configuration at each control period and prints one Markdown
table per period; the floor columns are the summary's ``band_free_infeasible_fraction`` and
``low_speed_fraction_floor`` of each run, computed with the robot's joint velocity limits (the
same limits every command is kept within). On the servo plant the stick events and stuck time
are added. ``--figure`` also draws the band-free qp's joint velocities at the first period with
the band |theta_dot| < v_s shaded, ``--preview-figure`` the preview policy's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

#: The band-free configuration: the default qp (interval signs, floors at 1.5 v_s, joint
#: acceleration bounded at 0.05 rad/s^2 per call, 2 s window ramps).
BAND_FREE: dict = {}


def configurations():
    return {
        "pinv": make_resolver("pinv"),
        "gpm (paper)": make_resolver("gpm"),
        "qp, keep signs (QpParameters.keep_signs())": make_resolver("qp", QpParameters.keep_signs()),
        "qp, default (interval signs)": make_resolver("qp", QpParameters(**BAND_FREE)),
        "qp, preview (sign_policy preview, 1 s ahead)": make_resolver("qp", QpParameters(**BAND_FREE, sign_policy="preview")),
        "qp, default + task_tolerance 3e-3": make_resolver("qp", QpParameters(**BAND_FREE, task_tolerance=3e-3)),
        "qp, preview + task_tolerance 3e-3": make_resolver("qp", QpParameters(**BAND_FREE, sign_policy="preview",
                                                                              task_tolerance=3e-3)),
    }


def row(label, s, wall, servo: bool):
    stick = f" {s['stick_events']} | {sum(s['stuck_time_s']):.1f} |" if servo else ""
    return (f"| {label} | {s['low_speed_fraction']:.2%} | {s['band_free_infeasible_fraction']:.2%} | "
            f"{s['low_speed_fraction_floor']:.2%} | {s['velocity_jumps']} | {max(s['peak_dq']):.3f} | "
            f"{max(s['peak_tau']):.3g} | {sum(s['torque_total_variation']):.4g} | {s['max_task_residual']:.1e} | "
            f"{s['final_position_error']:.1e} | {s['final_orientation_error']:.1e} | "
            f"{s['statuses']['ok']}/{s['statuses']['degraded']}/{s['statuses']['failed']} |{stick} {wall:.1f} |")


def figure(result, path: Path, label: str = "qp (default: interval signs)") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, sc = result.series, result.scenario
    v_s = sc.stribeck_velocity
    fig, ax = plt.subplots(figsize=(10, 5))
    ax.axhspan(-v_s, v_s, color="tab:red", alpha=0.2, label=f"band |θ̇| < v_s = {v_s:.2g} rad/s")
    for t in sc.window:
        ax.axvline(t, color="grey", lw=0.8, ls="--")
    for i in range(s["dq"].shape[1]):
        ax.plot(s["t"], s["dq"][:, i], lw=1.0, label=f"joint {i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("θ̇ (rad/s)")
    ax.set_title(f"{label}, h = {sc.control_period:g} s: "
                 f"{result.summary['low_speed_fraction']:.2%} of samples below v_s")
    ax.set_ylim(-0.05, 0.05)
    ax.legend(loc="upper right", fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=float, nargs="+", default=[0.1, 0.001])
    parser.add_argument("--figure", type=Path, help="the default qp's joint velocities at the first period")
    parser.add_argument("--preview-figure", type=Path, help="the same for the preview policy")
    parser.add_argument("--plant", choices=("kinematic", "servo"), default="kinematic")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    servo = args.plant == "servo"
    for index, period in enumerate(args.periods):
        scenario = Scenario(control_period=period, plant=args.plant)
        print(f"\nControl period {period:g} s, {args.plant} plant:\n")
        print("| resolver | below v_s | band-free infeasible | floor (pairs) | jumps | peak abs(θ̇) (rad/s) | "
              "peak abs(τ) (N m) | Σ torque variation (N m) | max task residual | final position error (m) | "
              "final orientation error (rad) | ok/degraded/failed |" + (" stick events | stuck time (s) |" if servo else "")
              + " wall (s) |")
        print("|---" * (15 if servo else 13) + "|")
        for label, resolver in configurations().items():
            start = time.perf_counter()
            result = simulate(model, scenario, resolver)
            print(row(label, result.summary, time.perf_counter() - start, servo), flush=True)
            if args.figure is not None and index == 0 and label == "qp, default (interval signs)":
                figure(result, args.figure)
            if args.preview_figure is not None and index == 0 and label.startswith("qp, preview ("):
                figure(result, args.preview_figure, "qp, sign_policy preview")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
