"""``stribeck simulate`` and ``stribeck compare``: run scenarios from the command line.

``register(subparsers)`` adds both subcommands to an ``argparse`` parser (the ``stribeck`` entry
point in :mod:`service.cli` calls it); ``python -m service.simulation_cli simulate ...`` works
standalone. Scenario options are SI (s, rad, rad/s); every one overrides ``--scenario FILE.json``,
which overrides the paper defaults. Exit status: 0 done, 2 invalid input (the message names the
field or the flag), 1 the run failed or was interrupted, 3 the run finished but a run did not
reach its goal (final error above ``--goal-position-tolerance`` / ``--goal-orientation-tolerance``;
stderr says by how much; the outputs are written all the same).

Resolvers and their parameters are read exactly as the HTTP API reads them: ``--param KEY=VALUE``
uses the wire names (``lambda``, not the Python attribute ``lambda_``) and is checked by the same
wire models (:mod:`schemas.resolvers`), and ``compare`` variants are the entries of
``POST /v1/compare`` (resolver, parameters, label), labelled the same way.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Sequence

from pydantic import TypeAdapter, ValidationError
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from schemas.resolvers import client_errors
from schemas.simulation import DEFAULT_SIMULATE_RESOLVER, CompareEntry
from solvers.model import FreeFloatingModel
from solvers.resolvers import RESOLVER_NAMES
from solvers.robot import RobotDescriptionError, builtin_robots, load_robot
from solvers.simulation import Scenario, ScenarioError, SimulationResult, compare

from .extras import MissingExtra, installed
from .problems import ServiceError
from .translate import compare_labels, resolver_for
from .subcommands import run_subcommands

#: (summary key, label, how lists are reduced, format) of the printed table.
TABLE_ROWS = (
    ("low_speed_fraction", "fraction below v_s", None, "{:.2%}"),
    ("low_speed_fraction_floor", "  floor at this run's states (fraction below v_s)", None, "{:.2%}"),
    ("band_free_infeasible_fraction", "  samples with no band-free theta_dot", None, "{:.2%}"),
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
    ("ee_position_error_rms", "EE position error rms (m)", None, "{:.2e}"),
    ("ee_position_error_max", "EE position error max (m)", None, "{:.2e}"),
    ("ee_orientation_error_rms", "EE orientation error rms (rad)", None, "{:.2e}"),
    ("ee_orientation_error_max", "EE orientation error max (rad)", None, "{:.2e}"),
    ("joint_velocity_error_rms", "joint velocity error rms (rad/s)", None, "{:.2e}"),
    ("stick_events", "stick events", None, "{:d}"),
    ("stuck_time_s", "stuck time, sum over joints (s)", sum, "{:.1f}"),
    ("peak_motor_torque", "peak motor torque (N m)", None, "{:.3g}"),
    ("motor_torque_total_variation", "motor torque total variation (N m)", None, "{:.4g}"),
    ("torque_saturation_time_s", "torque saturation time, sum (s)", sum, "{:.1f}"),
)
TABLE_TITLE = "metric (window [t1, t2] unless final/base)"
#: The rows ``stribeck band`` prints: the run's share below v_s against the band-free floor.
BAND_KEYS = ("low_speed_fraction", "low_speed_fraction_floor", "band_free_infeasible_fraction")

EXIT_INVALID = 2
EXIT_FAILED = 1
EXIT_GOAL_NOT_REACHED = 3


def _value(text: str) -> Any:
    """A ``key=value`` value: JSON if it parses (numbers, true, null, lists), else the string."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _pair(item: str, option: str) -> tuple[str, Any]:
    key, sep, value = item.partition("=")
    if not sep or not key.strip():
        raise ScenarioError(option, f"expected key=value, got {item!r}")
    return key.strip(), _value(value)


def _pairs(items: Sequence[str] | None, option: str) -> dict[str, Any]:
    """KEY=VALUE pairs as a block; a dotted key fills a nested block (``preview.horizon=2``)."""
    block: dict[str, Any] = {}
    for item in items or ():
        key, value = _pair(item, option)
        *parents, name = key.split(".")
        target = block
        for parent in parents:
            target = target.setdefault(parent, {})
            if not isinstance(target, dict):
                raise ScenarioError(option, f"{key}: {parent} is a value, not a block")
        target[name] = value
    return block


class _Variant(argparse.Action):
    """``compare --resolver NAME``: starts a variant; the ``--param`` and ``--label`` after it
    belong to it, as the fields of one entry of ``POST /v1/compare``."""

    def __call__(self, parser, namespace, values, option_string=None):
        variants = getattr(namespace, "variants", None) or []
        variants.append({"resolver": values, "params": [], "label": None})
        namespace.variants = variants


class _VariantField(argparse.Action):
    """``compare --param KEY=VALUE`` / ``--label TEXT``: a field of the latest ``--resolver``."""

    def __call__(self, parser, namespace, values, option_string=None):
        variants = getattr(namespace, "variants", None)
        if not variants:
            parser.error(f"{option_string} applies to the --resolver before it: give --resolver NAME first")
        if self.dest == "params":
            variants[-1]["params"].append(values)
        elif variants[-1]["label"] is not None:
            parser.error(f"{option_string}: one label per --resolver")
        else:
            variants[-1]["label"] = values


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("scenario (defaults: paper section 4; SI units)")
    group.add_argument("--scenario", type=Path, help="JSON file with scenario fields (the layout of the JSON output's scenario)")
    group.add_argument("--robot", help="built-in robot name or a robot TOML file (default: paper_arm)")
    group.add_argument("--duration", type=float,
                       help="t_final, s (default 40; without --window the window keeps its place, [3, 37] s of 40 s)")
    group.add_argument("--control-period", type=float, help="control period h, s (default 0.1; 0.001 = 1 kHz)")
    group.add_argument("--window", type=float, nargs=2, metavar=("T1", "T2"), help="optimisation window, s (default 3 37)")
    group.add_argument("--q0", type=float, nargs="+", help="initial joint angles, rad")
    group.add_argument("--target-pose", type=float, nargs=6, metavar="X", help="goal x y z (m) and orientation (rad)")
    group.add_argument("--orientation-convention", choices=("rpy", "rotvec"))
    group.add_argument("--task", choices=("pose", "position"))
    group.add_argument("--clik-gain", type=float, help="CLIK gain K, 1/s (default 1)")
    group.add_argument("--stribeck-velocity", type=float, nargs="+", metavar="V_S",
                       help="v_s, rad/s: one value, or one per joint (m/s for a prismatic joint); default the robot's")
    group.add_argument("--friction", choices=("lugre", "paper", "none"), help="friction mode (default lugre)")
    group.add_argument("--friction-param", action="append", metavar="KEY=VALUE", help="LuGre parameter, e.g. sigma0=1e5 (repeatable)")
    group.add_argument("--seed", type=int, help="seed of the paper friction mode (default 0)")
    group.add_argument("--velocity-jump-threshold", type=float, help="rad/s (default 0.5 deg/s)")
    group.add_argument("--friction-substep", type=float, help="longest LuGre sub-step, s (default 1e-3)")
    group.add_argument("--plant", choices=("kinematic", "servo"), help="kinematic (default) or servo (dynamics + friction + joint servo)")
    group.add_argument("--physics-step", type=float, help="servo plant's integration step, s (default 2.5e-5)")
    group.add_argument("--servo-param", action="append", metavar="KEY=VALUE",
                       help="servo parameter, e.g. bandwidth=30, dq_now=command, command_profile=ramp (repeatable)")
    group.add_argument("--friction-scale", type=float, nargs="+", help="per-joint factor on the friction torque (default 1 each)")
    group.add_argument("--position-limit-gain", type=float,
                       help="share of the gap to a position limit a joint may close per period (default 0.5)")
    group.add_argument("--goal-position-tolerance", type=float, help="final position error counted as reached, m (default 0.01)")
    group.add_argument("--goal-orientation-tolerance", type=float,
                       help="final orientation error counted as reached, rad (default 0.01)")
    out = parser.add_argument_group("output (checked before the run starts)")
    out.add_argument("--json", type=Path, help="write summary and series as JSON")
    out.add_argument("--csv", type=Path, help="write the series as CSV (compare: one file per variant, name suffixed with its label)")
    out.add_argument("--plot", type=Path, help="write a PNG figure (Fig. 3/4 style)")
    out.add_argument("--max-points", type=int, help="decimate JSON/CSV series to about this many samples (>= 2)")
    out.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    out.add_argument("--quiet", action="store_true", help="no progress bar")


SCENARIO_OPTIONS = (
    "duration", "control_period", "window", "q0", "target_pose", "orientation_convention", "task", "clik_gain",
    "stribeck_velocity", "seed", "velocity_jump_threshold", "friction_substep", "plant", "physics_step", "friction_scale",
    "position_limit_gain", "goal_position_tolerance", "goal_orientation_tolerance",
)


def scenario_from_args(args: argparse.Namespace, robot) -> Scenario:
    """The scenario the options describe: options over the ``--scenario`` file, over the robot's
    v_s and ``[defaults]`` and the paper's defaults (:meth:`Scenario.for_robot`)."""
    changes: dict[str, Any] = {}
    if args.scenario is not None:
        try:
            data = json.loads(args.scenario.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ScenarioError("scenario", f"cannot read {args.scenario}: {exc}") from None
        if not isinstance(data, dict):
            raise ScenarioError("scenario", "the file must hold a JSON object")
        changes.update(data)
    changes.update({name: getattr(args, name) for name in SCENARIO_OPTIONS if getattr(args, name) is not None})
    if args.stribeck_velocity is not None and len(args.stribeck_velocity) == 1:  # one value for every joint
        changes["stribeck_velocity"] = args.stribeck_velocity[0]
    friction = _pairs(args.friction_param, "friction")
    if args.friction is not None:
        friction["mode"] = args.friction
    if friction:
        changes["friction"] = {**changes.get("friction", {}), **friction}
    servo = _pairs(args.servo_param, "servo")
    if servo:
        changes["servo"] = {**changes.get("servo", {}), **servo}
    return Scenario.for_robot(robot, changes)


def model_from_args(args: argparse.Namespace) -> FreeFloatingModel:
    """The robot of ``--robot``: a built-in name, else a robot file; an unknown name lists the
    built-in robots."""
    if not args.robot:
        return FreeFloatingModel()
    robots = builtin_robots()
    if args.robot in robots:
        return FreeFloatingModel(robots[args.robot])
    if not Path(args.robot).exists():
        raise ScenarioError("robot", f"unknown robot {args.robot!r}: built-in robots are {', '.join(sorted(robots))}, "
                            "or give the path of a robot TOML file")
    try:
        return FreeFloatingModel(load_robot(args.robot))
    except (OSError, RobotDescriptionError) as exc:
        raise ScenarioError("robot", f"{args.robot}: {exc}") from None


def _wire_error(exc: ValidationError, resolver: str) -> ScenarioError:
    """The first problem of a resolver's wire entry, named as the CLI spells it."""
    error = client_errors(exc.errors(), root_is_choice=True)[0]
    location = [str(part) for part in error["loc"]]
    if location == ["resolver"]:
        return ScenarioError("resolver", f"{resolver!r}: {error['msg']}; choose one of {', '.join(RESOLVER_NAMES)}")
    if location and location[0] == "label":
        return ScenarioError("label", error["msg"])
    # the parameter's wire name follows the block's (the resolver's) name
    key = ".".join(location[location.index(resolver) + 1:]) if resolver in location else ".".join(location)
    if not key:
        return ScenarioError("param", f"{resolver}: {error['msg']}")
    if error["type"] == "extra_forbidden":
        return ScenarioError("param", f"{resolver} has no parameter {key!r}")
    return ScenarioError("param", f"{resolver} {key}: {error['msg']}")


#: CompareEntry is a discriminated union on ``resolver`` (one variant per resolver): validated
#: through an adapter.
_COMPARE_ENTRY = TypeAdapter(CompareEntry)


def compare_entry(resolver: str, params: dict[str, Any] | None = None, label: str | None = None) -> CompareEntry:
    """The ``POST /v1/compare`` entry for a resolver, its ``--param`` values and ``--label``."""
    wire: dict[str, Any] = {"resolver": resolver}
    if params:
        if resolver == "pinv":
            raise ScenarioError("param", "pinv has no parameters")
        wire[resolver] = params
    if label is not None:
        wire["label"] = label
    try:
        return _COMPARE_ENTRY.validate_python(wire)
    except ValidationError as exc:
        raise _wire_error(exc, resolver) from None


def build_resolver(entry: CompareEntry):
    """The resolver of a wire entry, built as the HTTP API builds it."""
    try:
        return resolver_for(entry)
    except ServiceError as exc:
        raise ScenarioError("resolver" if exc.status == 503 else "param", f"{exc.field or entry.resolver}: {exc.detail}") from None


def _entries(args: argparse.Namespace) -> list[CompareEntry]:
    if args.command in ("simulate", "band"):
        return [compare_entry(args.resolver, _pairs(args.param, "param"))]
    variants = getattr(args, "variants", None)
    if variants and args.resolvers is not None:
        raise ScenarioError("resolvers", "give either --resolvers NAME... or --resolver NAME [--param ...] [--label ...] per variant")
    if not variants:
        return [compare_entry(name) for name in args.resolvers or RESOLVER_NAMES]
    return [compare_entry(v["resolver"], _pairs(v["params"], "param"), v["label"]) for v in variants]


def summary_rows(results: Sequence[SimulationResult], keys: Sequence[str] | None = None) -> list[list[str]]:
    """The printed table's rows (metric label, then one formatted cell per run); ``keys``: only
    those metrics (no status and timing rows)."""
    rows = []
    prismatic = any("prismatic" in result.joint_types for result in results)
    for key, label, reduce, fmt in TABLE_ROWS:
        if keys is not None and key not in keys:
            continue
        if prismatic and key == "peak_dq":  # a max over joints of mixed units
            label = "peak |dq| (rad/s; m/s if prismatic)"
        cells = []
        for result in results:
            value = result.summary[key]
            cells.append(fmt.format(reduce(value) if reduce else value))
        rows.append([label, *cells])
    if keys is not None:
        return rows
    rows.append(["statuses ok/degraded/failed", *(
        "/".join(str(r.summary["statuses"][s]) for s in ("ok", "degraded", "failed")) for r in results)])
    rows.append(["solve time p50/p99 (us)", *(
        f"{r.summary['solve_time_us']['p50']:.0f}/{r.summary['solve_time_us']['p99']:.0f}" for r in results)])
    rows.append(["time at a joint limit, sum over joints (s)", *(f"{sum(r.summary['limit_time_s']):.1f}" for r in results)])
    rows.append(["goal reached", *("yes" if r.summary["goal_reached"] else "NO" for r in results)])
    rows.append(["wall time (s)", *(f"{r.summary['wall_time_s']:.2f}" for r in results)])
    return rows


def goal_misses(results: Sequence[SimulationResult], labels: Sequence[str]) -> list[str]:
    """One line per run that did not reach its goal, saying by how much."""
    lines = []
    for result, label in zip(results, labels):
        summary, scenario = result.summary, result.scenario
        if not summary["goal_reached"]:
            lines.append(
                f"goal not reached: {label} ends {summary['final_position_error']:.3g} m and "
                f"{summary['final_orientation_error']:.3g} rad from the goal (tolerances "
                f"{scenario.goal_position_tolerance:g} m, {scenario.goal_orientation_tolerance:g} rad; time at a "
                f"joint limit {sum(summary['limit_time_s']):.3g} s)"
            )
    return lines


def summary_table(results: Sequence[SimulationResult], labels: Sequence[str], title: str,
                  keys: Sequence[str] | None = None) -> Table:
    table = Table(title=title)
    table.add_column(escape(TABLE_TITLE))
    for label in labels:
        table.add_column(escape(label), justify="right")
    for row in summary_rows(results, keys):
        table.add_row(*(escape(cell) for cell in row))
    return table


def markdown_table(results: Sequence[SimulationResult], labels: Sequence[str], keys: Sequence[str] | None = None) -> str:
    """The summary table as GitHub Markdown (pipes in cells escaped)."""
    def line(cells) -> str:
        return "| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |"

    lines = [line([TABLE_TITLE, *labels]), "|---|" + "---:|" * len(labels)]
    lines += [line(row) for row in summary_rows(results, keys)]
    return "\n".join(lines)


def _scenario_title(scenario: Scenario) -> str:
    return (f"{scenario.duration:g} s at {1 / scenario.control_period:g} Hz, window {scenario.window[0]:g}-{scenario.window[1]:g} s, "
            f"task {scenario.task}, friction {scenario.friction.mode}, plant {scenario.plant}")


def _csv_paths(path: Path, labels: Sequence[str]) -> list[Path]:
    if len(labels) == 1:
        return [path]
    return [path.with_name(f"{path.stem}-{_file_part(label)}{path.suffix}") for label in labels]


def _file_part(label: str) -> str:
    """A label as part of a file name: path separators and spaces become '_'."""
    return "".join(c if c.isalnum() or c in "-_.#=+" else "_" for c in label)


def check_outputs(args: argparse.Namespace, labels: Sequence[str]) -> None:
    """Fail before the run, naming the flag, when an output file could not be written."""
    if args.max_points is not None and args.max_points < 2:
        raise ScenarioError("--max-points", f"must be >= 2, got {args.max_points}")
    if args.plot is not None and not installed("plots"):
        raise ScenarioError("--plot", MissingExtra("plots").detail)
    outputs = [("--json", args.json), ("--plot", args.plot)]
    if args.csv is not None:
        outputs += [("--csv", path) for path in _csv_paths(args.csv, labels)]
    for flag, path in outputs:
        if path is None:
            continue
        directory = path.parent
        if path.is_dir():
            raise ScenarioError(flag, f"{path} is a directory, not a file")
        if not directory.is_dir():
            raise ScenarioError(flag, f"cannot write {path}: directory {directory} does not exist")
        if not os.access(directory, os.W_OK | os.X_OK):
            raise ScenarioError(flag, f"cannot write {path}: directory {directory} is not writable")
        if path.exists() and not os.access(path, os.W_OK):
            raise ScenarioError(flag, f"cannot write {path}: the file is not writable")


def _run(args: argparse.Namespace, console: Console) -> list[str]:
    """Run, print and write; returns the goal misses (:func:`goal_misses`)."""
    entries = _entries(args)
    labels = compare_labels(entries)
    check_outputs(args, labels)
    model = model_from_args(args)
    scenario = scenario_from_args(args, model.robot)
    resolvers = [build_resolver(entry) for entry in entries]
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), console=console, disable=args.quiet, transient=True) as bar:
        task = bar.add_task(escape(", ".join(labels)), total=1.0)
        results = compare(model, scenario, resolvers, progress=lambda f: bar.update(task, completed=f))
    keys = BAND_KEYS if args.command == "band" else None
    if args.markdown:
        console.print(markdown_table(results, labels, keys), markup=False, highlight=False, soft_wrap=True)
    else:
        console.print(summary_table(results, labels, _scenario_title(scenario), keys))
    _write_outputs(args, results, labels, console)
    return goal_misses(results, labels)


def _write_outputs(args: argparse.Namespace, results: list[SimulationResult], labels: list[str],
                   console: Console) -> None:
    if args.json is not None:
        payload = [r.to_json_dict(args.max_points) for r in results]
        if len(payload) > 1:
            payload = [{"label": label, **run} for label, run in zip(labels, payload)]
        with _replaced_when_written(args.json) as partial:
            partial.write_text(json.dumps(payload[0] if len(payload) == 1 else payload, allow_nan=False))
        console.print(f"wrote {args.json}", markup=False, highlight=False)
    if args.csv is not None:
        for result, path in zip(results, _csv_paths(args.csv, labels)):
            with _replaced_when_written(path) as partial:
                (result.decimate(args.max_points) if args.max_points else result).to_csv(partial)
            console.print(f"wrote {path}", markup=False, highlight=False)
    if args.plot is not None:
        from .plots import plot_compare, plot_run  # matplotlib only when a figure is asked for

        with _replaced_when_written(args.plot) as partial:
            if len(results) == 1:
                plot_run(results[0], partial)
            else:
                plot_compare(results, partial, labels=labels)
        console.print(f"wrote {args.plot}", markup=False, highlight=False)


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


PARAM_HELP = ("resolver parameter by its HTTP name, e.g. lambda=-2 or factor=sun (gpm), margin=0.2, backend=osqp or "
              "preview.horizon=2 (qp; a dot names a field of a nested block); values are JSON where they parse "
              "(numbers, true, null, lists); repeatable")


def _add_one_run_options(parser) -> None:
    """The options of a subcommand that runs one scenario with one resolver."""
    parser.add_argument("--resolver", default=DEFAULT_SIMULATE_RESOLVER,
                        help=f"one of {', '.join(RESOLVER_NAMES)} (default {DEFAULT_SIMULATE_RESOLVER}, as POST /v1/simulate)")
    parser.add_argument("--param", action="append", metavar="KEY=VALUE", help=PARAM_HELP)
    _add_scenario_options(parser)
    parser.set_defaults(func=run_command)


def register(subparsers) -> None:
    """Add the ``simulate`` and ``compare`` subcommands to an argparse subparsers object.

    Both set ``func=run_command``: after ``parse_args``, ``sys.exit(args.func(args))`` runs them.
    """
    sim = subparsers.add_parser("simulate", help="run one scenario with one resolver",
                                description="Run one scenario with one resolver and print its summary.")
    _add_one_run_options(sim)
    band = subparsers.add_parser(
        "band", help="the band-free floor along one run",
        description="Run one scenario with one resolver and print its share of samples below v_s against the "
        "physical floor: the samples at which no theta_dot meets the task with every joint at v_s <= |theta_dot_i| "
        "<= theta_dot_max,i (the robot's velocity limits), and the least share below v_s a choice of theta_dot at each "
        "of the run's own states could have had (for those states only). --csv writes the series, forced_in_band among them.",
    )
    _add_one_run_options(band)
    cmp_ = subparsers.add_parser(
        "compare", help="run one scenario with several resolvers",
        description="Run the same scenario with several resolvers (or several parameter sets of one) and print a "
        "side-by-side table. Either --resolvers NAME... (defaults), or one --resolver NAME per variant, each "
        "followed by its own --param and --label: e.g. --resolver gpm --label paper --resolver gpm --param "
        "lambda=-2 --label strong.",
    )
    variants = cmp_.add_argument_group("variants (the entries of POST /v1/compare)")
    variants.add_argument("--resolvers", nargs="+", help=f"resolvers with default parameters (default: {' '.join(RESOLVER_NAMES)})")
    variants.add_argument("--resolver", action=_Variant, dest="variants", metavar="NAME",
                          help="start a variant with this resolver (repeatable)")
    variants.add_argument("--param", action=_VariantField, dest="params", metavar="KEY=VALUE",
                          help="a parameter of the variant before it; " + PARAM_HELP)
    variants.add_argument("--label", action=_VariantField, dest="label", metavar="TEXT",
                          help="the variant's name in the table, files and figure (default: the resolver; repeats get #2, #3)")
    _add_scenario_options(cmp_)
    cmp_.set_defaults(func=run_command, variants=None)
    from .plan_cli import register as register_plan  # plan_cli builds on this module

    register_plan(subparsers)


def run_command(args: argparse.Namespace, console: Console | None = None, body=None) -> int:
    """Run a parsed ``simulate``/``compare`` command (or ``body(args, console)``, which returns the
    goal misses, for another command of the same exit statuses); returns the exit status."""
    console = console or Console()
    err = Console(stderr=True)
    restore = _interrupt_on_sigterm()
    try:
        misses = (body or _run)(args, console)
    except ScenarioError as exc:
        err.print(f"invalid input: {exc}", markup=False, highlight=False, soft_wrap=True)
        return EXIT_INVALID
    except KeyboardInterrupt:
        err.print("interrupted")
        return EXIT_FAILED
    except (OSError, ValueError) as exc:
        err.print(f"failed: {exc}", markup=False, highlight=False, soft_wrap=True)
        return EXIT_FAILED
    finally:
        restore()
    for line in misses:
        err.print(line, markup=False, highlight=False, soft_wrap=True)
    return EXIT_GOAL_NOT_REACHED if misses else 0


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
    return run_subcommands("python -m service.simulation_cli", "Run simulation scenarios from the command line.",
                           register, argv)


if __name__ == "__main__":
    sys.exit(main())
