"""``stribeck simulate`` and ``stribeck compare``: run scenarios from the command line.

``register(subparsers)`` adds both subcommands to an ``argparse`` parser (the ``stribeck`` entry
point in :mod:`service.cli` calls it); ``python -m solvers.simulation.cli simulate ...`` works
standalone. Scenario options are SI (s, rad, rad/s); every one overrides ``--scenario FILE.json``,
which overrides the paper defaults. Exit status: 0 done, 2 invalid input (the message names the
field), 1 the run failed or was interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Sequence

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..model import FreeFloatingModel
from ..resolvers import RESOLVER_NAMES, UnknownResolverError, make_resolver
from ..robot import RobotDescriptionError, builtin_robots, load_robot
from .runner import SimulationResult, compare, simulate
from .scenario import Scenario, ScenarioError

#: (summary key, label, how lists are reduced, format) of the printed table.
TABLE_ROWS = (
    ("low_speed_fraction", "fraction below v_s", None, "{:.2%}"),
    ("low_speed_time_s", "time below v_s, sum over joints (s)", sum, "{:.1f}"),
    ("velocity_jumps", "velocity jumps (steps)", None, "{:d}"),
    ("peak_joint_acceleration", "peak joint acceleration (rad/s^2)", None, "{:.3g}"),
    ("sign_changes", "sign changes, sum over joints", sum, "{:d}"),
    ("peak_dq", "peak |dq| (rad/s)", max, "{:.3g}"),
    ("peak_tau", "peak |tau| (N m)", max, "{:.3g}"),
    ("torque_total_variation", "torque total variation, sum (N m)", sum, "{:.4g}"),
    ("max_task_residual", "max task residual", None, "{:.2e}"),
    ("final_position_error", "final position error (m)", None, "{:.2e}"),
    ("final_orientation_error", "final orientation error (rad)", None, "{:.2e}"),
    ("base_rotation", "base rotation (rad)", None, "{:.4f}"),
)

EXIT_INVALID = 2
EXIT_FAILED = 1


def _value(text: str) -> Any:
    """A ``key=value`` value: JSON if it parses (numbers, true, lists), else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _pairs(items: Sequence[str] | None, option: str) -> dict[str, Any]:
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ScenarioError(option, f"expected key=value, got {item!r}")
        out[key.strip()] = _value(value)
    return out


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("scenario (defaults: paper section 4; SI units)")
    group.add_argument("--scenario", type=Path, help="JSON file with scenario fields (Scenario.to_dict layout)")
    group.add_argument("--robot", help="built-in robot name or a robot TOML file (default: paper_arm)")
    group.add_argument("--duration", type=float, help="t_final, s (default 40)")
    group.add_argument("--control-period", type=float, help="control period h, s (default 0.1; 0.001 = 1 kHz)")
    group.add_argument("--window", type=float, nargs=2, metavar=("T1", "T2"), help="optimisation window, s (default 3 37)")
    group.add_argument("--q0", type=float, nargs="+", help="initial joint angles, rad")
    group.add_argument("--target-pose", type=float, nargs=6, metavar="X", help="goal x y z (m) and orientation (rad)")
    group.add_argument("--orientation-convention", choices=("rpy", "rotvec"))
    group.add_argument("--task", choices=("pose", "position"))
    group.add_argument("--clik-gain", type=float, help="CLIK gain K, 1/s (default 1)")
    group.add_argument("--stribeck-velocity", type=float, help="v_s, rad/s (default 0.2 deg/s)")
    group.add_argument("--friction", choices=("lugre", "paper", "none"), help="friction mode (default lugre)")
    group.add_argument("--friction-param", action="append", metavar="KEY=VALUE", help="LuGre parameter, e.g. sigma0=1e5 (repeatable)")
    group.add_argument("--seed", type=int, help="seed of the paper friction mode (default 0)")
    group.add_argument("--velocity-jump-threshold", type=float, help="rad/s (default 0.5 deg/s)")
    group.add_argument("--friction-substep", type=float, help="longest LuGre sub-step, s (default 1e-3)")
    out = parser.add_argument_group("output")
    out.add_argument("--json", type=Path, help="write summary and series as JSON")
    out.add_argument("--csv", type=Path, help="write the series as CSV (compare: one file per resolver, name suffixed)")
    out.add_argument("--plot", type=Path, help="write a PNG figure (Fig. 3/4 style)")
    out.add_argument("--max-points", type=int, help="decimate JSON/CSV series to about this many samples")
    out.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    out.add_argument("--quiet", action="store_true", help="no progress bar")


SCENARIO_OPTIONS = (
    "duration", "control_period", "window", "q0", "target_pose", "orientation_convention", "task", "clik_gain",
    "stribeck_velocity", "seed", "velocity_jump_threshold", "friction_substep",
)


def scenario_from_args(args: argparse.Namespace, robot_stribeck_velocity: float | None = None) -> Scenario:
    """The scenario the options describe: file, then options, over the paper defaults with the
    robot's own v_s (``robot_stribeck_velocity``) when given."""
    scenario = Scenario()
    if robot_stribeck_velocity is not None:
        scenario = scenario.with_changes(stribeck_velocity=float(robot_stribeck_velocity))
    if args.scenario is not None:
        try:
            data = json.loads(args.scenario.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ScenarioError("scenario", f"cannot read {args.scenario}: {exc}") from None
        if not isinstance(data, dict):
            raise ScenarioError("scenario", "the file must hold a JSON object")
        scenario = Scenario.from_dict(data, base=scenario)
    changes = {name: getattr(args, name) for name in SCENARIO_OPTIONS if getattr(args, name) is not None}
    friction = _pairs(args.friction_param, "friction")
    if args.friction is not None:
        friction["mode"] = args.friction
    if friction:
        changes["friction"] = friction
    return scenario.with_changes(**changes) if changes else scenario


def model_from_args(args: argparse.Namespace) -> FreeFloatingModel:
    if not args.robot:
        return FreeFloatingModel()
    robots = builtin_robots()
    if args.robot in robots:
        return FreeFloatingModel(robots[args.robot])
    try:
        return FreeFloatingModel(load_robot(args.robot))
    except (OSError, RobotDescriptionError) as exc:
        raise ScenarioError("robot", f"{args.robot}: {exc}") from None


def build_resolver(name: str, parameters: dict[str, Any]):
    """A resolver by name with some of its parameter dataclass's fields replaced."""
    try:
        resolver = make_resolver(name)
    except UnknownResolverError as exc:
        raise ScenarioError("resolver", str(exc)) from None
    except ImportError as exc:
        raise ScenarioError("resolver", f"{name!r} is not available here: {exc}") from None
    if not parameters:
        return resolver
    try:
        return make_resolver(name, dataclasses.replace(resolver.parameters, **parameters))
    except (TypeError, ValueError) as exc:
        raise ScenarioError("param", f"{name}: {exc}") from None


def summary_table(results: Sequence[SimulationResult], title: str) -> Table:
    table = Table(title=title)
    table.add_column(escape("metric (window [t1, t2] unless final/base)"))
    for result in results:
        table.add_column(result.resolver, justify="right")
    for key, label, reduce, fmt in TABLE_ROWS:
        cells = []
        for result in results:
            value = result.summary[key]
            cells.append(fmt.format(reduce(value) if reduce else value))
        table.add_row(label, *cells)
    table.add_row("statuses ok/degraded/failed", *(
        "/".join(str(r.summary["statuses"][s]) for s in ("ok", "degraded", "failed")) for r in results))
    table.add_row("solve time p50/p99 (us)", *(
        f"{r.summary['solve_time_us']['p50']:.0f}/{r.summary['solve_time_us']['p99']:.0f}" for r in results))
    table.add_row("wall time (s)", *(f"{r.summary['wall_time_s']:.2f}" for r in results))
    return table


def markdown_table(table: Table) -> str:
    """The rich table as GitHub Markdown (rich markup escapes undone, pipes escaped)."""
    def cell(text) -> str:
        return str(text).replace("\\[", "[").replace("|", "\\|")

    headers = [cell(c.header) for c in table.columns]
    rows = [[cell(value) for value in column._cells] for column in table.columns]
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" if i == 0 else "---:" for i in range(len(headers))) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in zip(*rows)]
    return "\n".join(lines)


def _scenario_title(scenario: Scenario) -> str:
    return (f"{scenario.duration:g} s at {1 / scenario.control_period:g} Hz, window {scenario.window[0]:g}-{scenario.window[1]:g} s, "
            f"task {scenario.task}, friction {scenario.friction.mode}")


def _run(args: argparse.Namespace, resolvers: list, console: Console) -> list[SimulationResult]:
    model = model_from_args(args)
    scenario = scenario_from_args(args, model.robot.stribeck_velocity)
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), console=console, disable=args.quiet, transient=True) as bar:
        task = bar.add_task(", ".join(r.name for r in resolvers), total=1.0)
        results = compare(model, scenario, resolvers, progress=lambda f: bar.update(task, completed=f))
    table = summary_table(results, _scenario_title(scenario))
    if args.markdown:
        console.print(markdown_table(table), markup=False, highlight=False, soft_wrap=True)
    else:
        console.print(table)
    _write_outputs(args, results, console)
    return results


def _write_outputs(args: argparse.Namespace, results: list[SimulationResult], console: Console) -> None:
    from .plots import plot_compare, plot_run  # matplotlib only when a figure is asked for

    if args.json is not None:
        payload = [r.to_json_dict(args.max_points) for r in results]
        with _replaced_when_written(args.json) as partial:
            partial.write_text(json.dumps(payload[0] if len(payload) == 1 else payload, allow_nan=False))
        console.print(f"wrote {args.json}")
    if args.csv is not None:
        for result in results:
            path = args.csv if len(results) == 1 else args.csv.with_name(f"{args.csv.stem}-{result.resolver}{args.csv.suffix}")
            with _replaced_when_written(path) as partial:
                (result.decimate(args.max_points) if args.max_points else result).to_csv(partial)
            console.print(f"wrote {path}")
    if args.plot is not None:
        with _replaced_when_written(args.plot) as partial:
            if len(results) == 1:
                plot_run(results[0], partial)
            else:
                plot_compare(results, partial)
        console.print(f"wrote {args.plot}")


@contextlib.contextmanager
def _replaced_when_written(path: Path):
    """A temporary path beside ``path`` (same suffix: matplotlib reads the format from it), renamed
    over ``path`` only once completely written, so an interrupted run (SIGTERM, Ctrl-C, a full
    disk) never leaves a truncated output file; the temporary file is removed on failure."""
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    try:
        yield partial
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def _simulate_command(args: argparse.Namespace, console: Console) -> None:
    _run(args, [build_resolver(args.resolver, _pairs(args.param, "param"))], console)


def _compare_command(args: argparse.Namespace, console: Console) -> None:
    _run(args, [build_resolver(name, {}) for name in args.resolvers], console)


def register(subparsers) -> None:
    """Add the ``simulate`` and ``compare`` subcommands to an argparse subparsers object.

    Both set ``func=run_command``: after ``parse_args``, ``sys.exit(args.func(args))`` runs them.
    """
    sim = subparsers.add_parser("simulate", help="run one scenario with one resolver",
                                description="Run one scenario with one resolver and print its summary.")
    sim.add_argument("--resolver", default="pinv", help=f"one of {', '.join(RESOLVER_NAMES)} (default pinv)")
    sim.add_argument("--param", action="append", metavar="KEY=VALUE", help="resolver parameter, e.g. lambda_=-2 (repeatable)")
    _add_scenario_options(sim)
    sim.set_defaults(handler=_simulate_command, func=run_command)
    cmp_ = subparsers.add_parser("compare", help="run one scenario with several resolvers",
                                 description="Run the same scenario with several resolvers and print a side-by-side table.")
    cmp_.add_argument("--resolvers", nargs="+", default=list(RESOLVER_NAMES), help="default: pinv gpm qp")
    _add_scenario_options(cmp_)
    cmp_.set_defaults(handler=_compare_command, func=run_command)


def run_command(args: argparse.Namespace, console: Console | None = None) -> int:
    """Run a parsed ``simulate``/``compare`` command; returns the exit status."""
    console = console or Console()
    err = Console(stderr=True)
    restore = _interrupt_on_sigterm()
    try:
        args.handler(args, console)
    except ScenarioError as exc:
        err.print(f"invalid input: {exc}", markup=False, highlight=False)
        return EXIT_INVALID
    except KeyboardInterrupt:
        err.print("interrupted")
        return EXIT_FAILED
    except (OSError, ValueError) as exc:
        err.print(f"failed: {exc}", markup=False, highlight=False)
        return EXIT_FAILED
    finally:
        restore()
    return 0


def _interrupt_on_sigterm():
    """Make SIGTERM interrupt like Ctrl-C (KeyboardInterrupt), so that cleanup runs: no output is
    left half-written. Returns a function restoring the previous handler (no-op off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = signal.getsignal(signal.SIGTERM)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    return lambda: signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m solvers.simulation.cli", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True)
    register(subparsers)
    args = parser.parse_args(argv)
    return run_command(args)


if __name__ == "__main__":
    sys.exit(main())
