"""The margin above v_s, chosen on the servo plant: the band-free qp at several margins.

    python bench/band_margin.py [--margins 0.01 0.1 0.25 0.5 1 2] [--periods 0.1] [--plant servo]

Runs the paper scenario on the plant (default the closed-loop servo plant, where the measured
theta_dot is what counts) with pinv and the band-free qp configuration of bench/band_table.py at
each margin, and prints low_speed_fraction, stick events, stuck time, peak |tau| and the torque
variation of each run (Markdown).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.band_table import BAND_FREE  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--margins", type=float, nargs="+", default=[0.01, 0.1, 0.25, 0.5, 1.0, 2.0])
    parser.add_argument("--periods", type=float, nargs="+", default=[0.1])
    parser.add_argument("--plant", choices=("kinematic", "servo"), default="servo")
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    print("| period (s) | resolver | margin | below v_s | stick events | stuck time (s) | peak abs(τ) (N m) | "
          "Σ torque variation (N m) | jumps |")
    print("|---|---|---|---|---|---|---|---|---|")
    for period in args.periods:
        scenario = Scenario(control_period=period, plant=args.plant)
        runs = [("pinv", "-", make_resolver("pinv"))]
        runs += [("qp band-free", f"{margin:g}", make_resolver("qp", QpParameters(**{**BAND_FREE, "margin": margin})))
                 for margin in args.margins]
        for label, margin, resolver in runs:
            s = simulate(model, scenario, resolver).summary
            print(f"| {period:g} | {label} | {margin} | {s['low_speed_fraction']:.2%} | {s['stick_events']} | "
                  f"{sum(s['stuck_time_s']):.1f} | {max(s['peak_tau']):.3g} | {sum(s['torque_total_variation']):.4g} | "
                  f"{s['velocity_jumps']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
