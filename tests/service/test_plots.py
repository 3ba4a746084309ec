"""Figures: PNG to a path or a file object, the +-v_s band and the window drawn where they belong."""

import io

import numpy as np
import pytest
from matplotlib.image import imread

from service.plots import plot_compare, plot_run

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def band_and_window(axis):
    spans = [p for p in axis.patches if p.get_label().startswith("|dq| < v_s")]
    vlines = sorted(line.get_xdata()[0] for line in axis.get_lines() if line.get_linestyle() == "--")
    return spans, vlines


def test_plot_run_to_path_and_file_object(default_runs, tmp_path):
    result = default_runs["pinv"]
    path = tmp_path / "run.png"
    figure = plot_run(result, path)
    assert path.read_bytes()[:8] == PNG_MAGIC
    height, width = imread(path).shape[:2]
    assert width > 600 and height > 500
    buffer = io.BytesIO()
    plot_run(result, buffer)
    assert buffer.getvalue()[:8] == PNG_MAGIC
    velocity, torque, reversals = figure.axes[:3]
    spans, vlines = band_and_window(velocity)
    assert len(spans) == 1
    low, high = spans[0].get_y(), spans[0].get_y() + spans[0].get_height()
    v_s_deg = np.rad2deg(result.scenario.stribeck_velocity)
    assert np.isclose(low, -v_s_deg) and np.isclose(high, v_s_deg)
    for axis in (velocity, torque, reversals):
        assert band_and_window(axis)[1] == [3.0, 37.0]
    # one series per joint, drawn as dots: the samples, not lines painted between them
    joints = [line for line in torque.get_lines() if line.get_marker() == "."]
    assert len(joints) == 7 and all(line.get_linestyle() == "None" for line in joints)
    assert np.allclose(joints[0].get_ydata(), result.series["tau"][:, 0])


def test_every_panel_has_a_legend_naming_the_window_and_units(default_runs):
    figure = plot_run(default_runs["gpm"], io.BytesIO())
    velocity, torque, reversals = figure.axes[:3]
    for axis in (velocity, torque, reversals):
        legend = [text.get_text() for text in axis.get_legend().get_texts()]
        assert "window [t1, t2] = [3, 37] s" in legend
    assert "joint1" in [text.get_text() for text in velocity.get_legend().get_texts()]
    assert "deg/s" in velocity.get_ylabel() and "rad/s" in velocity.get_ylabel()
    assert "N m" in torque.get_ylabel() and reversals.get_xlabel() == "time (s)"


def test_reversal_panel_counts_the_sign_changes(default_runs):
    """The chattering gpm run: one tick per sign change of each joint, the summary's count over
    the whole run (the summary counts inside the window only, so it is a lower bound)."""
    result = default_runs["gpm"]
    figure = plot_run(result, io.BytesIO())
    ticks = [len(collection.get_positions()) for collection in figure.axes[2].collections]
    signs = np.sign(result.series["dq"])
    expected = [int(np.sum(signs[1:, j] * signs[:-1, j] < 0)) for j in range(7)]
    assert ticks == expected
    assert all(total >= inside for total, inside in zip(ticks, result.summary["sign_changes"]))
    assert max(ticks) > 50  # this run chatters: the panel has something to show


def test_plot_compare_side_by_side(default_runs):
    results = [default_runs["pinv"], default_runs["gpm"]]
    buffer = io.BytesIO()
    figure = plot_compare(results, buffer, labels=["baseline", "paper GPM"])
    assert buffer.getvalue()[:8] == PNG_MAGIC
    assert len(figure.axes) == 6  # two columns of velocity, torque and reversal panels
    titles = [ax.get_title() for ax in figure.axes[:2]]
    assert titles[0].startswith("baseline") and titles[1].startswith("paper GPM")
    with pytest.raises(ValueError, match="labels"):
        plot_compare(results, io.BytesIO(), labels=["one"])
    with pytest.raises(ValueError, match="results"):
        plot_compare([], io.BytesIO())
