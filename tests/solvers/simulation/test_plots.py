"""Figures: PNG to a path or a file object, the +-v_s band and the window drawn where they belong."""

import io

import numpy as np
import pytest
from matplotlib.image import imread

from solvers.simulation.plots import plot_compare, plot_run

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
    velocity, torque = figure.axes[:2]
    spans, vlines = band_and_window(velocity)
    assert len(spans) == 1
    low, high = spans[0].get_y(), spans[0].get_y() + spans[0].get_height()
    v_s_deg = np.rad2deg(result.scenario.stribeck_velocity)
    assert np.isclose(low, -v_s_deg) and np.isclose(high, v_s_deg)
    assert vlines == [3.0, 37.0] and band_and_window(torque)[1] == [3.0, 37.0]
    assert len([line for line in torque.get_lines() if line.get_linestyle() == "-"]) == 7


def test_plot_compare_side_by_side(default_runs):
    results = [default_runs["pinv"], default_runs["gpm"]]
    buffer = io.BytesIO()
    figure = plot_compare(results, buffer, labels=["baseline", "paper GPM"])
    assert buffer.getvalue()[:8] == PNG_MAGIC
    assert len(figure.axes) == 4
    titles = [ax.get_title() for ax in figure.axes[:2]]
    assert titles[0].startswith("baseline") and titles[1].startswith("paper GPM")
    with pytest.raises(ValueError, match="labels"):
        plot_compare(results, io.BytesIO(), labels=["one"])
    with pytest.raises(ValueError, match="results"):
        plot_compare([], io.BytesIO())
