"""Paired statistics: against known distributions and hand-countable cases."""

import numpy as np
import pytest

from solvers.sweep import difference_statistics, paired_statistics


def _row(label, s, **metrics):
    summary = {
        "low_speed_fraction": 0.0, "low_speed_time_s": [0.0], "velocity_jumps": 0, "peak_joint_acceleration": 0.0,
        "sign_changes": [0], "peak_dq": [0.0], "peak_tau": [0.0], "torque_total_variation": [0.0],
        "max_task_residual": 0.0, "final_position_error": 0.0, "final_orientation_error": 0.0, "base_rotation": 0.0,
    }
    summary.update(metrics)
    return {"label": label, "scenario_index": s, "summary": summary}


def test_bootstrap_interval_matches_the_normal_theory_for_a_large_sample():
    rng = np.random.default_rng(3)
    sigma, n = 2.0, 400
    d = rng.normal(1.0, sigma, n)
    stats = difference_statistics(d)
    lo, hi = stats["ci95"]
    half_width = 1.96 * d.std(ddof=1) / np.sqrt(n)
    assert lo < d.mean() < hi
    assert (hi - lo) / 2 == pytest.approx(half_width, rel=0.1)
    assert stats["mean_difference"] == pytest.approx(d.mean())
    # Seeded: the same data give the same interval; another seed a (slightly) different one.
    assert difference_statistics(d)["ci95"] == stats["ci95"]
    assert difference_statistics(d, seed=1)["ci95"] != stats["ci95"]


def test_coverage_of_the_interval_is_near_95_percent():
    rng = np.random.default_rng(11)
    hits = sum(lo <= 0.5 <= hi for lo, hi in (difference_statistics(rng.normal(0.5, 1.0, 40), resamples=500)["ci95"]
                                              for _ in range(200)))
    assert 0.88 <= hits / 200 <= 0.99


def test_pairs_differences_b_minus_a_and_win_rate_counts_ties_half():
    rows = []
    a_values = [1.0, 2.0, 3.0, 4.0]
    b_values = [0.5, 2.0, 3.5, 1.0]  # b lower (wins) in 0 and 3, tie in 1, loses in 2
    for s, (a, b) in enumerate(zip(a_values, b_values)):
        rows += [_row("gpm", s, final_position_error=a), _row("qp", s, final_position_error=b)]
    rows.append(_row("qp", 9, final_position_error=100.0))  # no gpm partner: not paired, left out
    stats = next(s for s in paired_statistics(rows, ["gpm", "qp"]) if s["metric"] == "final_position_error")
    d = np.array(b_values) - np.array(a_values)
    assert (stats["a"], stats["b"], stats["n"]) == ("gpm", "qp", 4)
    assert stats["mean_difference"] == pytest.approx(d.mean())
    assert stats["median_difference"] == pytest.approx(np.median(d))
    assert (stats["wins"], stats["ties"]) == (2, 1)
    assert stats["win_rate"] == pytest.approx(2.5 / 4)


def test_lists_reduce_as_the_table_does_and_identical_variants_give_a_point_interval():
    rows = [_row("a", 0, torque_total_variation=[1.0, 2.0], peak_tau=[3.0, 1.0]),
            _row("b", 0, torque_total_variation=[2.0, 2.0], peak_tau=[1.0, 5.0])]
    stats = {s["metric"]: s for s in paired_statistics(rows, ["a", "b"])}
    assert stats["torque_total_variation"]["mean_difference"] == 1.0  # sum 4 - sum 3
    assert stats["peak_tau"]["mean_difference"] == 2.0  # max 5 - max 3
    assert stats["base_rotation"]["ci95"] == [0.0, 0.0] and stats["base_rotation"]["win_rate"] == 0.5


def test_failed_runs_and_three_variants():
    rows = [_row(label, 0) for label in ("pinv", "gpm", "qp")]
    rows[1]["summary"] = None  # gpm failed on scenario 0
    stats = paired_statistics(rows, ["pinv", "gpm", "qp"], metrics=["velocity_jumps"])
    assert [(s["a"], s["b"], s["n"]) for s in stats] == [("pinv", "gpm", 0), ("pinv", "qp", 1), ("gpm", "qp", 0)]
    assert stats[0]["mean_difference"] is None and stats[0]["ci95"] is None
