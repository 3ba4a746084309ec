"""Figures of a sweep: per metric, the distribution of each variant over the scenarios (ECDFs).

matplotlib (the ``plots`` extra) is imported at the first figure (:func:`service.plots.new_figure`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from solvers.sweep import metric_values

from .plots import new_figure

#: Axis labels with units.
METRIC_LABELS = {
    "low_speed_fraction": "share of (joint, sample) below v_s",
    "low_speed_time_s": "time below v_s, sum over joints (s)",
    "velocity_jumps": "velocity jumps (steps)",
    "peak_joint_acceleration": "peak joint acceleration (rad/s^2)",
    "sign_changes": "sign changes, sum over joints",
    "peak_dq": "peak |dq| (rad/s)",
    "peak_tau": "peak |tau| (N m)",
    "torque_total_variation": "torque total variation, sum over joints (N m)",
    "max_task_residual": "max task residual",
    "final_position_error": "final position error (m)",
    "final_orientation_error": "final orientation error (rad)",
    "base_rotation": "base rotation (rad)",
}


def plot_metric(rows: Sequence[dict[str, Any]], labels: Sequence[str], metric: str, out) -> None:
    """ECDF of ``metric`` over the scenarios, one line per variant, written as PNG to ``out``."""
    fig = new_figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.subplots()
    for label in labels:
        values = [metric_values(r["summary"])[metric] for r in rows if r["label"] == label and r["summary"] is not None]
        if values:
            ax.ecdf(values, label=f"{label} (n={len(values)})")
    ax.set_xlabel(METRIC_LABELS.get(metric, metric))
    ax.set_ylabel("share of scenarios <= x")
    ax.set_title(f"{metric} over the sweep's scenarios")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(out, format="png", dpi=100)
