"""``stribeck sweep SPEC.json --out DIR``: a sweep from the command line, resumable.

The spec is the JSON of ``POST /v1/sweeps`` (:class:`schemas.sweeps.SweepSpec`). Finished runs are
committed to ``DIR/sweep.sqlite`` as they finish (one transaction per batch, the job store the
server uses), so an interrupted sweep (Ctrl-C, SIGTERM, SIGKILL, a crash) is resumed by the same
command, which runs only the missing runs. At the end the command writes ``DIR/rows.csv``,
``DIR/rows.parquet``, ``DIR/statistics.json`` and ``DIR/plot-METRIC.png``, and prints the paired
statistics. The Parquet file needs the ``parquet`` extra and the figures the ``plots`` extra; without
one, the command says so before running (``--no-parquet`` and ``--no-plots`` skip them). Exit
status: 0 done, 2 invalid input (the message names the field) or a missing extra, 1 failed or
interrupted (rerun to resume).
"""

from __future__ import annotations

import argparse
import fcntl
import os
import signal
import threading
import sys
import uuid
from pathlib import Path

from pydantic import ValidationError
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from schemas.sweeps import SweepSpec

from .extras import MissingExtra, installed
from .job_store import JobStore
from .problems import ServiceError, field_name
from .sweep_engines import ENGINES, EngineUnavailable, make_engine
from .subcommands import run_subcommands
from .sweeps import KIND, plan_for, run_sweep, spec_id, write_outputs

EXIT_INVALID = 2
EXIT_FAILED = 1
#: Metrics of the printed table (all of them are in statistics.json).
TABLE_METRICS = ("low_speed_fraction", "velocity_jumps", "torque_total_variation", "final_position_error",
                 "final_orientation_error")


def register(subparsers) -> None:
    sweep = subparsers.add_parser(
        "sweep", help="run a sweep: many scenarios x resolver variants, with paired statistics",
        description=__doc__.split("\n\n")[0])
    sweep.add_argument("spec", type=Path, metavar="SPEC.json", help="the sweep spec (the body of POST /v1/sweeps)")
    sweep.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (created; resumable)")
    sweep.add_argument("--engine", choices=ENGINES, help="where runs execute (default: the spec's engine, else local)")
    sweep.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    sweep.add_argument("--batch-size", type=int, default=1, help="runs per task and per commit (default 1)")
    sweep.add_argument("--ray-address", help="Ray cluster address (default: RAY_ADDRESS, else a local Ray instance)")
    sweep.add_argument("--no-plots", action="store_true", help="skip the PNG figures (which need stribeck[plots])")
    sweep.add_argument("--no-parquet", action="store_true", help="skip rows.parquet (which needs stribeck[parquet])")
    sweep.add_argument("--markdown", action="store_true", help="print the statistics table as Markdown")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=sweep_command)


def _invalid(err: Console, message: str) -> int:
    err.print(f"invalid input: {message}", markup=False, highlight=False, soft_wrap=True)  # one line, however long
    return EXIT_INVALID


class _InvalidInput(Exception):
    """What :func:`sweep_command` reports as invalid input (exit status 2), in one line."""


def sweep_command(args: argparse.Namespace) -> int:
    console, err = Console(), Console(stderr=True)
    try:
        spec = _checked_spec(args)
        plan, engine = _plan_and_engine(spec, args)
    except _InvalidInput as exc:
        return _invalid(err, str(exc))
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / ".lock", "w") as lock:  # held until the command ends: one sweep per directory
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return _invalid(err, f"--out: another stribeck sweep is running in {args.out}")
        try:
            store, job_id, owner = _open_job(args.out, spec, plan)
        except _InvalidInput as exc:
            return _invalid(err, str(exc))
        resumed = len(store.done_indices(job_id))
        if resumed:
            console.print(f"resuming: {resumed} of {plan.runs_total} runs already in {args.out}")
        try:
            state = _run(args, store, job_id, plan, engine, spec, owner, resumed, console)
        except KeyboardInterrupt:
            store.finish(job_id, "cancelled", result=None)
            err.print(f"interrupted: {store.get(job_id).runs_done} of {plan.runs_total} runs are kept in {args.out}; "
                      "rerun the same command to finish")
            return EXIT_FAILED
        except EngineUnavailable as exc:
            return _invalid(err, f"engine: {exc}")
        except Exception as exc:
            err.print(f"failed: {exc}", markup=False, highlight=False)
            return EXIT_FAILED
        _report(args, store, job_id, plan, state, console)
        return 0 if state == "done" else EXIT_FAILED


def _checked_spec(args: argparse.Namespace) -> SweepSpec:
    """The spec file validated, with the flags over it; the flags checked, and the extras the
    outputs need installed (refused before the runs, not after them)."""
    try:
        spec = SweepSpec.model_validate_json(args.spec.read_bytes())
    except OSError as exc:
        raise _InvalidInput(f"spec: cannot read {args.spec}: {exc}") from None
    except ValidationError as exc:
        raise _InvalidInput("; ".join(f"{field_name(e['loc']) or 'spec'}: {e['msg']}" for e in exc.errors())) from None
    if args.engine is not None:
        spec = spec.model_copy(update={"engine": args.engine})
    if args.workers is not None and args.workers < 1:
        raise _InvalidInput("--workers: must be >= 1")
    if args.batch_size < 1:
        raise _InvalidInput("--batch-size: must be >= 1")
    for extra, needed, flag in (("plots", not args.no_plots, "--no-plots"), ("parquet", not args.no_parquet, "--no-parquet")):
        if needed and not installed(extra):
            raise _InvalidInput(f"{MissingExtra(extra).detail} (or {flag})")
    return spec


def _plan_and_engine(spec: SweepSpec, args: argparse.Namespace):
    """The sweep's plan (every grid point translated and checked) and the engine that runs it."""
    from .robots import RobotRegistry

    try:
        registry = RobotRegistry("paper_arm")
        plan = plan_for(spec, registry.get)
        engine = make_engine(spec.engine, args.workers, ray_address=args.ray_address)
    except ServiceError as exc:
        raise _InvalidInput(f"{exc.field}: {exc.detail}" if exc.field else exc.detail) from None
    except EngineUnavailable as exc:
        raise _InvalidInput(f"engine: {exc}") from None
    return plan, engine


def _open_job(out: Path, spec: SweepSpec, plan) -> tuple[JobStore, str, str]:
    """(the store, the job id, this command's owner name): the job of ``spec`` in ``out``'s store,
    created or reopened to resume, and claimed. A store holding another spec's job is refused."""
    store = JobStore(out / "sweep.sqlite")
    job_id = spec_id(spec)
    others = [job for job in store.jobs(KIND) if job.id != job_id]
    if others:
        raise _InvalidInput(f"--out: {out} holds the results of a different spec; use another directory")
    known = {job.id: job for job in store.jobs(KIND)}
    if job_id not in known:
        store.create(KIND, spec.model_dump(mode="json"), plan.runs_total, job_id)
    else:
        store.reopen(job_id)
    owner = f"cli-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    store.claim(job_id, owner)
    return store, job_id, owner


def _run(args, store: JobStore, job_id: str, plan, engine, spec: SweepSpec, owner: str, resumed: int,
         console: Console) -> str:
    """Run the missing runs with a progress bar; the job's final state. SIGTERM interrupts like
    Ctrl-C (KeyboardInterrupt): the caller marks the job interrupted and nothing half-written is left."""
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("runs"), TimeElapsedColumn(),
                      TextColumn("ETA"), TimeRemainingColumn(), console=console, disable=args.quiet) as bar:
            task = bar.add_task("sweep", total=plan.runs_total, completed=resumed)
            return run_sweep(store, job_id, plan, engine, robot=spec.scenario.robot, owner=owner,
                             batch_size=args.batch_size, progress=lambda done, total: bar.update(task, completed=done))
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _report(args, store: JobStore, job_id: str, plan, state: str, console: Console) -> None:
    """Write the outputs (rows, statistics, figures) and print the statistics table and a summary line."""
    job = store.get(job_id)
    statistics = job.result["statistics"]
    write_outputs(args.out, store.rows(job_id), statistics, plan.labels, plots=not args.no_plots,
                  parquet=not args.no_parquet)
    if args.markdown:
        console.print(statistics_markdown(statistics, TABLE_METRICS), markup=False, highlight=False, soft_wrap=True)
    else:
        console.print(statistics_table(statistics, TABLE_METRICS))
    failed = sum(1 for row in store.rows(job_id) if row["error"])
    console.print(f"{state}: {job.runs_done} runs ({failed} failed) -> {args.out}/rows.csv, "
                  + ("" if args.no_parquet else "rows.parquet, ") + "statistics.json"
                  + ("" if args.no_plots else ", plot-*.png"))


COLUMNS = ("metric", "b - a", "n", "mean", "95 % CI", "median", "win rate of b")


def statistics_cells(statistics: list[dict], metrics) -> list[list[str]]:
    """One row of text cells (:data:`COLUMNS`) per statistic of ``metrics`` with paired runs."""
    return [
        [s["metric"], f"{s['b']} - {s['a']}", str(s["n"]), f"{s['mean_difference']:.4g}",
         f"[{s['ci95'][0]:.4g}, {s['ci95'][1]:.4g}]", f"{s['median_difference']:.4g}", f"{s['win_rate']:.2f}"]
        for s in statistics if s["metric"] in metrics and s["n"] > 0
    ]


def statistics_table(statistics: list[dict], metrics) -> Table:
    table = Table(title="paired differences b - a over the scenarios (lower is better: win = b lower)")
    for column in COLUMNS:
        table.add_column(escape(column), justify="left" if column in ("metric", "b - a") else "right",
                         no_wrap=column == "metric")
    for cells in statistics_cells(statistics, metrics):
        table.add_row(*(escape(cell) for cell in cells))
    return table


def statistics_markdown(statistics: list[dict], metrics) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|---|---|" + "---:|" * (len(COLUMNS) - 2)]
    lines += ["| " + " | ".join(cells) + " |" for cells in statistics_cells(statistics, metrics)]
    return "\n".join(lines)


def main(argv=None) -> int:
    return run_subcommands("python -m service.sweep_cli", "Run parameter sweeps from the command line.", register, argv)


if __name__ == "__main__":
    sys.exit(main())
