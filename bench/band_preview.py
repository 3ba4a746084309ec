"""What bounded acceleration costs: the band-free qp against the least share below v_s that a
motion along ker J at that acceleration could have had on the qp's own states, knowing the whole
path (an estimate for those states only: bench/plan_table.py has the closed-loop planner).

    python bench/band_preview.py [--control-period 0.1] [--accelerations 0.02 0.05 0.08 0.2]

For each a_max: the paper scenario (kinematic plant) with the band-free qp of bench/band_table.py
at ``max_acceleration`` = a_max, and on that run's own states the whole-path estimate of
bench/slew_floor.py (``solvers.band.slew_limited_floor``, reach a_max h / max_i |n_i| per step,
window samples counted, from pinv where the optimisation starts). Printed: the run's
``low_speed_fraction``, peak |tau| and torque variation beside that estimate (Markdown).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.band_table import BAND_FREE  # noqa: E402
from bench.slew_floor import run_with_slew_floor  # noqa: E402
from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--control-period", type=float, default=0.1)
    parser.add_argument("--accelerations", type=float, nargs="+", default=[0.02, 0.05, 0.08, 0.2])
    args = parser.parse_args(argv)
    model = FreeFloatingModel()
    scenario = Scenario(control_period=args.control_period)
    h = scenario.control_period
    print(f"h = {h:g} s, kinematic plant")
    print("| max_acceleration (rad/s²) | band-free qp below v_s | least on the qp's own states at that acceleration (estimate) | "
          "peak abs(τ) (N m) | Σ torque variation (N m) | jumps |")
    print("|---|---|---|---|---|---|")
    for accel in args.accelerations:
        result, least = run_with_slew_floor(model, scenario, QpParameters(**{**BAND_FREE, "max_acceleration": accel}))
        s = result.summary
        print(f"| {accel:g} | {s['low_speed_fraction']:.2%} | {least:.2%} | {max(s['peak_tau']):.3g} | "
              f"{sum(s['torque_total_variation']):.4g} | {s['velocity_jumps']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
