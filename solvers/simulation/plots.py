"""Figures like the paper's Fig. 3/4: joint velocities with the +-v_s band, and joint torques.

Headless (matplotlib's Agg backend, no display needed). ``out`` is a path or a binary file object;
the format is PNG. Both functions also return the matplotlib ``Figure``.
"""

from __future__ import annotations

from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # headless: servers and CI have no display

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from .runner import SimulationResult  # noqa: E402

DPI = 110


def _draw(result: SimulationResult, velocity_axis, torque_axis, title: str) -> None:
    series, scenario = result.series, result.scenario
    t = series["t"]
    v_s = np.rad2deg(scenario.stribeck_velocity)
    names = result.joint_names or tuple(f"joint{i + 1}" for i in range(series["dq"].shape[1]))
    dq_deg = np.rad2deg(series["dq"])
    for i, name in enumerate(names):
        velocity_axis.plot(t, dq_deg[:, i], lw=1.0, label=name)
        torque_axis.plot(t, series["tau"][:, i], lw=1.0, label=name)
    # the crawling band |theta_dot| < v_s and the optimisation window [t1, t2]
    velocity_axis.axhspan(-v_s, v_s, color="tab:red", alpha=0.15, lw=0, label=f"|dq| < v_s = {v_s:.2g} deg/s")
    for axis in (velocity_axis, torque_axis):
        for edge in scenario.window:
            axis.axvline(edge, color="0.3", ls="--", lw=0.8)
        axis.grid(True, alpha=0.3)
    summary = result.summary
    velocity_axis.set_title(
        f"{title}\nbelow v_s: {100 * summary['low_speed_fraction']:.1f} %, jumps: {summary['velocity_jumps']}, "
        f"torque TV: {sum(summary['torque_total_variation']):.3g} N m",
        fontsize=9,
    )
    velocity_axis.set_ylabel("joint velocity (deg/s)")
    torque_axis.set_ylabel("joint torque (N m)")
    torque_axis.set_xlabel("time (s)")


def _symlog(velocity_axis, torque_axis, v_s_deg: float) -> None:
    """Velocities span ~100x v_s and chattering torques ~100x the smooth ones: symmetric-log axes
    (linear within +-v_s and +-T_s) keep the band and the small values readable next to the peaks."""
    velocity_axis.set_yscale("symlog", linthresh=max(v_s_deg, 1e-6))
    torque_axis.set_yscale("symlog", linthresh=1.0)


def _save(figure: Figure, out) -> None:
    figure.savefig(out, format="png", dpi=DPI)


def plot_run(result: SimulationResult, out) -> Figure:
    """One run: joint velocities (with the +-v_s band and [t1, t2]) above the joint torques."""
    figure = Figure(figsize=(8, 6.5), layout="constrained")
    velocity_axis, torque_axis = figure.subplots(2, 1, sharex=True)
    _draw(result, velocity_axis, torque_axis, f"{result.resolver} ({result.scenario.friction.mode} friction)")
    _symlog(velocity_axis, torque_axis, np.rad2deg(result.scenario.stribeck_velocity))
    velocity_axis.legend(fontsize=7, ncol=4, loc="upper right")
    _save(figure, out)
    return figure


def plot_compare(results: Sequence[SimulationResult], out, labels: Sequence[str] | None = None) -> Figure:
    """Several runs side by side (one column each), sharing the velocity and torque axes."""
    if not results:
        raise ValueError("results: need at least one run to plot")
    labels = list(labels) if labels is not None else [r.resolver for r in results]
    if len(labels) != len(results):
        raise ValueError("labels: need one label per result")
    figure = Figure(figsize=(4.2 * len(results), 6.5), layout="constrained")
    axes = figure.subplots(2, len(results), sharex=True, sharey="row", squeeze=False)
    for column, (result, label) in enumerate(zip(results, labels)):
        _draw(result, axes[0, column], axes[1, column], label)
        _symlog(axes[0, column], axes[1, column], np.rad2deg(result.scenario.stribeck_velocity))
        if column:
            axes[0, column].set_ylabel("")
            axes[1, column].set_ylabel("")
    axes[0, 0].legend(fontsize=7, ncol=2, loc="upper right")
    _save(figure, out)
    return figure
