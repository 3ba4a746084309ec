"""What each field of the qp block changes: the paper scenario with one field varied at a time.

Every row is the paper's 40 s manoeuvre (kinematic plant, h = 0.1 s unless a row says otherwise)
with the default qp and one ``qp`` field changed, as a request would send it. Printed as a
Markdown table: share of window samples below v_s, velocity jumps, peak |tau| and the sum of
|delta tau| over the window (N m), and the largest difference of the commands from the default
run's (rad/s): 0 means the field did not change this run.

    .venv/bin/python bench/qp_fields.py            # ~1 min on the development machine
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.parameters.fields import build  # noqa: E402
from solvers.resolvers import make_resolver  # noqa: E402
from solvers.resolvers.qp import QpParameters  # noqa: E402
from solvers.simulation import Scenario, simulate  # noqa: E402

#: (field, the qp block of the row): the default first, then one change per row.
ROWS = [
    ("(default)", {}),
    ("margin", {"margin": 0.01}),
    ("margin", {"margin": 1.0}),
    ("continuity_weight", {"continuity_weight": 0.0}),
    ("continuity_weight", {"continuity_weight": 10.0}),
    ("sign_policy", {"sign_policy": "keep"}),
    ("sign_policy", {"sign_policy": "preview"}),
    ("max_acceleration", {"max_acceleration": None}),
    ("max_acceleration", {"max_acceleration": 0.2}),
    ("preview", {"sign_policy": "preview", "preview": {"horizon": 3.0, "step": 0.1}}),
    ("task_tolerance", {"task_tolerance": 3e-3}),
    ("backend", {"backend": "daqp"}),
    ("fallbacks", {"fallbacks": ["osqp"]}),
    ("solver", {"backend": "qpsolvers", "solver": "proxqp"}),
    ("advanced", {"advanced": {"slack_linear_weight": 10.0, "slack_quadratic_weight": 10.0}}),
]


def main() -> int:
    model = FreeFloatingModel()
    scenario = Scenario()
    runs = [(field, block, simulate(model, scenario, make_resolver("qp", build(QpParameters, block))))
            for field, block in ROWS]
    reference = runs[0][2].series["dq_cmd"]
    print("paper scenario, kinematic plant, h = 0.1 s; one qp field changed per row")
    print("| field | qp block | below v_s | jumps | peak abs tau (N m) | sum abs d tau (N m) | max abs d dq_cmd vs default (rad/s) |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: |")
    for field, block, result in runs:
        s = result.summary
        difference = float(np.abs(result.series["dq_cmd"] - reference).max())
        print(f"| {field} | `{block}` | {s['low_speed_fraction']:.2%} | {s['velocity_jumps']} | {max(s['peak_tau']):.1f} | "
              f"{sum(s['torque_total_variation']):.0f} | {difference:.2g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
