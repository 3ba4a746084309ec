"""Paired statistics of a sweep: per metric and pair of variants, the difference b - a over scenarios.

Every variant runs the same scenarios (:mod:`.plan`), so the comparison is paired: for scenario
``s`` the difference is ``d_s = m_b(s) - m_a(s)``. Reported per (metric, a, b):

* ``mean_difference`` and ``median_difference`` of ``d`` over the scenarios both ran;
* ``ci95``: a 95 % percentile bootstrap interval of the mean difference (scipy.stats.bootstrap,
  resampling scenarios with replacement; seeded, so the same rows give the same interval);
* ``win_rate``: the share of scenarios where b did better than a. Every metric here is better
  lower (less time below v_s, fewer jumps, less torque jitter, smaller final errors), so b wins
  scenario ``s`` when ``d_s < 0``; a tie counts as half a win (the probability of superiority),
  so 0.5 means no difference either way. ``wins``, ``ties`` and ``n`` give the counts.

Lists in the summary (one value per joint) are reduced to one number as the simulator's table
does: time below v_s, sign changes and torque total variation summed over joints, peak rates and
torques as the maximum over joints.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

#: metric -> how a per-joint list reduces to one number (None: the summary holds a number).
STATISTIC_METRICS: dict[str, Any] = {
    "low_speed_fraction": None,
    "low_speed_time_s": sum,
    "velocity_jumps": None,
    "peak_joint_acceleration": None,
    "sign_changes": sum,
    "peak_dq": max,
    "peak_tau": max,
    "torque_total_variation": sum,
    "max_task_residual": None,
    "final_position_error": None,
    "final_orientation_error": None,
    "base_rotation": None,
}
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def metric_values(summary: Mapping[str, Any]) -> dict[str, float]:
    """The scalar value of every :data:`STATISTIC_METRICS` entry of one run's summary."""
    out = {}
    for name, reduce in STATISTIC_METRICS.items():
        value = summary[name]
        out[name] = float(reduce(value) if reduce is not None else value)
    return out


def paired_differences(
    values: Mapping[str, Mapping[int, Mapping[str, float]]], a: str, b: str, metric: str
) -> np.ndarray:
    """``m_b(s) - m_a(s)`` over the scenarios ``s`` both variants have a value for, in order of s.

    ``values`` maps a label to {scenario index: metric values}."""
    shared = sorted(set(values.get(a, {})) & set(values.get(b, {})))
    return np.array([values[b][s][metric] - values[a][s][metric] for s in shared], dtype=float)


def difference_statistics(
    differences: np.ndarray, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED
) -> dict[str, Any]:
    """Mean, median, bootstrap 95 % CI of the mean, win rate (b better when d < 0) of ``d``."""
    d = np.asarray(differences, dtype=float)
    n = int(d.size)
    if n == 0:
        return {"n": 0, "mean_difference": None, "median_difference": None, "ci95": None,
                "win_rate": None, "wins": 0, "ties": 0}
    mean = float(d.mean())
    if n < 2 or np.ptp(d) == 0.0:  # every resample has the same mean
        ci = [mean, mean]
    else:
        # scipy.stats is imported here, not at the top: sweep worker processes import this package
        # but never compute statistics, and scipy.stats is a third of their start-up imports.
        from scipy.stats import bootstrap

        # A generator seeded afresh per statistic: one interval does not depend on which others
        # were computed before it.
        result = bootstrap((d,), np.mean, n_resamples=resamples, confidence_level=0.95, method="percentile",
                           vectorized=True, random_state=np.random.default_rng(seed))
        ci = [float(result.confidence_interval.low), float(result.confidence_interval.high)]
    wins = int(np.count_nonzero(d < 0.0))
    ties = int(np.count_nonzero(d == 0.0))
    return {
        "n": n,
        "mean_difference": mean,
        "median_difference": float(np.median(d)),
        "ci95": ci,
        "win_rate": (wins + 0.5 * ties) / n,
        "wins": wins,
        "ties": ties,
    }


def paired_statistics(
    rows: Iterable[Mapping[str, Any]],
    labels: Sequence[str],
    metrics: Sequence[str] = tuple(STATISTIC_METRICS),
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> list[dict[str, Any]]:
    """Statistics for every metric and every pair (a, b) of ``labels`` with a before b.

    ``rows`` carry ``label``, ``scenario_index`` and ``summary`` (None for a run that failed: it
    leaves its scenario out of that pair)."""
    values: dict[str, dict[int, dict[str, float]]] = {label: {} for label in labels}
    for row in rows:
        if row.get("summary") is not None and row["label"] in values:
            values[row["label"]][int(row["scenario_index"])] = metric_values(row["summary"])
    out = []
    for metric in metrics:
        for i, a in enumerate(labels):
            for b in labels[i + 1:]:
                stats = difference_statistics(paired_differences(values, a, b, metric), resamples, seed)
                out.append({"metric": metric, "a": a, "b": b, **stats})
    return out
