"""Figures like the paper's Fig. 3/4: joint velocities with the +-v_s band, joint torques, and where
each joint reverses.

Headless (matplotlib's Agg backend, no display needed). ``out`` is a path or a binary file object;
the format is PNG. Both functions also return the matplotlib ``Figure``. matplotlib comes with the
``plots`` extra (``stribeck[plots]``) and is imported at the first figure (:func:`new_figure`).

Each run is one column of three panels, each with its own legend and units:

1. joint velocities in deg/s (the API, JSON and CSV use rad/s; degrees read better at the paper's
   v_s = 0.2 deg/s), with the crawling band |dq| < v_s shaded. A run whose joints have floors of
   their own (per-joint v_s, or a prismatic joint in m/s) plots each joint's velocity in units of
   its own floor, dq_i / v_s,i, so one band |dq_i / v_s,i| < 1 is every joint's own band;
2. joint torques, N m (N for a prismatic joint);
3. velocity reversals: a tick at every control step where a joint's velocity changes sign. A
   resolver that chatters flips a joint's sign every step, which a line plot draws as a solid
   block of colour; here it is a dense row of ticks for that joint, and the rows of the others
   stay readable.

Velocities and torques are drawn as one dot per control sample, not joined by lines: the
resolver commands one velocity per control period, and joining the samples of a joint that flips
sign every step would paint the area between them.

The optimisation window [t1, t2] is a pair of dashed lines in every panel, named in its legend.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from solvers.simulation import SimulationResult

from .extras import import_extra

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 110
#: Style of the sampled series: one small dot per control sample (module docstring).
SAMPLE_STYLE = {"linestyle": "none", "marker": ".", "markersize": 2.0}
WINDOW_STYLE = {"color": "0.3", "ls": "--", "lw": 0.8}
LEGEND_STYLE = {"fontsize": 6, "loc": "upper right", "framealpha": 0.85}


def _joint_names(result: SimulationResult) -> tuple[str, ...]:
    return result.joint_names or tuple(f"joint{i + 1}" for i in range(result.series["dq"].shape[1]))


def _window(axis, window) -> None:
    t1, t2 = window
    axis.axvline(t1, label=f"window [t1, t2] = [{t1:g}, {t2:g}] s", **WINDOW_STYLE)
    axis.axvline(t2, **WINDOW_STYLE)


def _reversal_times(t: np.ndarray, dq: np.ndarray) -> list[np.ndarray]:
    """Per joint, the times at which the velocity's sign differs from the previous sample's
    (exact zeros take no side: a joint at rest is not reversing)."""
    signs = np.sign(dq)
    times = []
    for joint in range(dq.shape[1]):
        s = signs[:, joint]
        flips = (s[1:] * s[:-1]) < 0.0
        times.append(t[1:][flips])
    return times


def _per_joint_floors(result: SimulationResult) -> bool:
    """Whether the run's joints have floors of their own: per-joint v_s or a prismatic joint."""
    return isinstance(result.scenario.stribeck_velocity, tuple) or "prismatic" in result.joint_types


def _velocity_view(result: SimulationResult) -> tuple[np.ndarray, float, str, str]:
    """(plotted velocities, the band's half-width, its legend entry, the axis label) of a run."""
    dq = result.series["dq"]
    if not _per_joint_floors(result):
        v_s = float(np.rad2deg(result.scenario.stribeck_velocity))
        return (np.rad2deg(dq), v_s, f"|dq| < v_s = {v_s:.2g} deg/s",
                "joint velocity (deg/s; symlog,\nlinear within ±v_s; the API uses rad/s)")
    floors = result.scenario.joint_stribeck_velocity(dq.shape[1])
    return (dq / floors, 1.0, "|dq_i| < v_s,i (each joint's own floor)",
            "joint velocity / own v_s (rad/s or m/s\nover v_s,i; symlog, linear within ±1)")


def _draw(result: SimulationResult, velocity_axis, torque_axis, reversal_axis, title: str) -> float:
    """Draw one run's column; returns the velocity band's half-width (for :func:`_symlog`)."""
    series, scenario = result.series, result.scenario
    t = series["t"]
    names = _joint_names(result)
    velocities, band, band_label, velocity_label = _velocity_view(result)
    if "prismatic" in result.joint_types:  # the legend says which joints are in m/s and N
        names = tuple(f"{name} ({unit})" for name, unit in zip(names, result.joint_units))
    colours = [f"C{i % 10}" for i in range(len(names))]
    for i, name in enumerate(names):
        velocity_axis.plot(t, velocities[:, i], color=colours[i], label=name, **SAMPLE_STYLE)
        torque_axis.plot(t, series["tau"][:, i], color=colours[i], label=name, **SAMPLE_STYLE)
    velocity_axis.axhspan(-band, band, color="tab:red", alpha=0.15, lw=0, label=band_label)
    # one row of ticks per joint, joint 1 on top
    reversals = _reversal_times(t, series["dq"])
    rows = np.arange(len(names))[::-1]
    reversal_axis.eventplot(reversals, lineoffsets=rows, linelengths=0.8, linewidths=0.6, colors=colours)
    reversal_axis.set_yticks(rows, names, fontsize=6)
    reversal_axis.set_ylim(-0.6, len(names) - 0.4)
    for axis in (velocity_axis, torque_axis, reversal_axis):
        _window(axis, scenario.window)
        axis.grid(True, alpha=0.3)
        axis.set_xlim(t[0], t[-1])
    summary = result.summary
    velocity_axis.set_title(
        f"{title}\nbelow v_s: {100 * summary['low_speed_fraction']:.1f} %, jumps: {summary['velocity_jumps']}, "
        f"torque TV: {sum(summary['torque_total_variation']):.3g} N m",
        fontsize=9,
    )
    velocity_axis.set_ylabel(velocity_label, fontsize=8)
    torque_unit = "N m, N if prismatic" if "prismatic" in result.joint_types else "N m"
    torque_axis.set_ylabel(f"joint torque ({torque_unit}; symlog,\nlinear within ±1)", fontsize=8)
    reversal_axis.set_ylabel("velocity reversals\n(sign changes per joint)", fontsize=8)
    reversal_axis.set_xlabel("time (s)")
    velocity_axis.legend(ncol=3, **LEGEND_STYLE)
    torque_axis.legend(ncol=3, **LEGEND_STYLE)
    # above the panel, where it hides no tick
    reversal_axis.legend(fontsize=6, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False, borderaxespad=0.1)
    return band


def _symlog(velocity_axis, torque_axis, band: float) -> None:
    """Velocities span ~100x v_s and chattering torques ~100x the smooth ones: symmetric-log axes
    (linear within the band and +-1 N m) keep the band and the small values readable next to the peaks."""
    velocity_axis.set_yscale("symlog", linthresh=max(band, 1e-6))
    torque_axis.set_yscale("symlog", linthresh=1.0)


def new_figure(**options) -> Figure:
    """A new headless matplotlib ``Figure`` (no pyplot: no global figure registry, no display).

    matplotlib is the ``plots`` extra: it is imported here, at the first figure, not with this
    module, so it costs nothing until a figure is asked for, and its absence raises
    :class:`service.extras.MissingExtra` (a 501, or one line from the CLI), not an ImportError."""
    matplotlib = import_extra("plots")
    matplotlib.use("Agg")  # headless: servers and CI have no display
    return import_extra("plots", "matplotlib.figure").Figure(**options)


def _save(figure: Figure, out) -> None:
    figure.savefig(out, format="png", dpi=DPI)


def plot_run(result: SimulationResult, out) -> Figure:
    """One run: joint velocities (with the +-v_s band and [t1, t2]), joint torques, reversals."""
    figure = new_figure(figsize=(8, 8.5), layout="constrained")
    velocity_axis, torque_axis, reversal_axis = figure.subplots(
        3, 1, sharex=True, gridspec_kw={"height_ratios": (3, 3, 2)})
    band = _draw(result, velocity_axis, torque_axis, reversal_axis, f"{result.resolver} ({result.scenario.friction.mode} friction)")
    _symlog(velocity_axis, torque_axis, band)
    _save(figure, out)
    return figure


def plot_compare(results: Sequence[SimulationResult], out, labels: Sequence[str] | None = None) -> Figure:
    """Several runs side by side (one column each), sharing the velocity and torque axes."""
    if not results:
        raise ValueError("results: need at least one run to plot")
    labels = list(labels) if labels is not None else [r.resolver for r in results]
    if len(labels) != len(results):
        raise ValueError("labels: need one label per result")
    figure = new_figure(figsize=(4.6 * len(results), 8.5), layout="constrained")
    axes = figure.subplots(3, len(results), sharex=True, sharey="row", squeeze=False,
                           gridspec_kw={"height_ratios": (3, 3, 2)})
    for column, (result, label) in enumerate(zip(results, labels)):
        band = _draw(result, axes[0, column], axes[1, column], axes[2, column], label)
        _symlog(axes[0, column], axes[1, column], band)
        if column:
            for row in range(3):
                axes[row, column].set_ylabel("")
    _save(figure, out)
    return figure
