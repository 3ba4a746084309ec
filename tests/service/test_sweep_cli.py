"""``stribeck sweep``: outputs, the local engine against direct runs, resume after SIGKILL, bad specs."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from schemas.sweeps import SweepSpec
from service.cli import main
from service.robots import RobotRegistry
from service.sweeps import plan_for, to_row
from solvers.sweep import PlanWorker

TIMINGS = ("wall_time_s", "solve_time_us")
ROOT = Path(__file__).resolve().parents[2]


def small_spec(count=2, duration=2.0, **changes):
    spec = {
        "variants": [{"resolver": "pinv"}, {"resolver": "gpm", "label": "paper"}],
        "scenario": {"duration": duration, "control_period": 0.1},
        "grid": {"friction.coulomb": [0.5, 1.0]},
        "random": {"count": count, "seed": 3, "goal_offset": 0.2},
    }
    spec.update(changes)
    return spec


def motion_rows(rows):
    """Rows without the entries that time the machine (they differ from run to run)."""
    out = []
    for row in rows:
        row = dict(row)
        if row["summary"] is not None:
            row["summary"] = {k: v for k, v in row["summary"].items() if k not in TIMINGS}
        out.append(row)
    return out


def direct_rows(spec: dict) -> list[dict]:
    """Every run of ``spec`` computed here, in order, without any engine."""
    parsed = SweepSpec.model_validate(spec)
    plan = plan_for(parsed, RobotRegistry("paper_arm").get)
    worker = PlanWorker(plan)
    return [to_row(worker.run_one(i), parsed.scenario.robot) for i in range(plan.runs_total)]


def stored_rows(out: Path) -> list[dict]:
    with sqlite3.connect(out / "sweep.sqlite") as db:
        return [json.loads(r[0]) for r in db.execute("SELECT row FROM job_rows ORDER BY run_index")]


def write_spec(tmp_path, spec) -> Path:
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def test_sweep_writes_rows_statistics_and_plots_equal_to_direct_runs(tmp_path, capsys):
    spec = small_spec()
    out = tmp_path / "out"
    assert main(["sweep", str(write_spec(tmp_path, spec)), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert "qp" not in capsys.readouterr().err
    rows = stored_rows(out)
    assert [r["run_index"] for r in rows] == list(range(8))
    assert motion_rows(rows) == motion_rows(direct_rows(spec))
    # Paired: both variants of a scenario ran the same scenario; the grid set the friction.
    assert rows[0]["scenario"] == rows[1]["scenario"] and rows[0]["label"] == "pinv" and rows[1]["label"] == "paper"
    assert [r["scenario"]["friction"]["coulomb"] for r in rows[::2]] == [0.5, 0.5, 1.0, 1.0]

    table = pq.read_table(out / "rows.parquet").to_pylist()
    assert [r["run_index"] for r in table] == list(range(8))
    assert [json.loads(r["scenario"]) for r in table] == [r["scenario"] for r in rows]
    assert [r["velocity_jumps"] for r in table] == [r["summary"]["velocity_jumps"] for r in rows]
    csv_lines = (out / "rows.csv").read_text().splitlines()
    assert len(csv_lines) == 9 and csv_lines[0].startswith('"run_index","scenario_index","label"')

    statistics = json.loads((out / "statistics.json").read_text())
    assert statistics["labels"] == ["pinv", "paper"]
    low = next(s for s in statistics["statistics"] if s["metric"] == "low_speed_fraction")
    differences = [b["summary"]["low_speed_fraction"] - a["summary"]["low_speed_fraction"]
                   for a, b in zip(rows[::2], rows[1::2])]
    assert (low["a"], low["b"], low["n"]) == ("pinv", "paper", 4)
    assert low["mean_difference"] == pytest.approx(sum(differences) / 4)
    assert low["ci95"][0] <= low["mean_difference"] <= low["ci95"][1]
    assert (out / "plot-low_speed_fraction.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resume_after_sigkill_redoes_only_the_missing_runs(tmp_path):
    spec = small_spec(count=6, duration=6.0)  # 24 runs of 60 steps
    path, out = write_spec(tmp_path, spec), tmp_path / "out"
    command = [sys.executable, "-m", "service.cli", "sweep", str(path), "--out", str(out), "--workers", "1",
               "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # Its own session, so the kill reaches the pool's worker and fork server too.
    process = subprocess.Popen(command, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        done = 0
        while time.monotonic() < deadline and process.poll() is None:
            if (out / "sweep.sqlite").exists():
                try:
                    done = len(stored_rows(out))
                except sqlite3.OperationalError:  # the table is being created
                    done = 0
            if done >= 3:
                break
            time.sleep(0.05)
        assert process.poll() is None, process.communicate()
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait(30)
    kept = stored_rows(out)
    assert 3 <= len(kept) < 24

    rerun = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"resuming: {len(kept)} of 24 runs" in rerun.stdout
    final = stored_rows(out)
    assert [r["run_index"] for r in final] == list(range(24))  # each once
    assert final[:len(kept)] == kept or {r["run_index"]: r for r in final} | {r["run_index"]: r for r in kept} == \
        {r["run_index"]: r for r in final}  # what finished before the kill is kept as it was
    assert motion_rows(final) == motion_rows(direct_rows(spec))
    assert len((out / "rows.csv").read_text().splitlines()) == 25


def test_bad_spec_names_the_field(tmp_path, capsys):
    bad = small_spec(grid={"stribeck_velocity": [0.003, -1.0]})
    assert main(["sweep", str(write_spec(tmp_path, bad)), "--out", str(tmp_path / "o")]) == 2
    assert "grid.stribeck_velocity[1]" in capsys.readouterr().err
    # A combination the simulator refuses: control period not dividing the grid's duration.
    bad = small_spec(grid={"duration": [2.0, 2.05]})
    assert main(["sweep", str(write_spec(tmp_path, bad)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "scenario.control_period" in err and "grid point {'duration': 2.05}" in err


def test_another_spec_in_the_same_directory_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    spec = small_spec(count=1, grid=None)
    assert main(["sweep", str(write_spec(tmp_path, spec)), "--out", str(out), "--quiet", "--no-plots", "--workers", "1"]) == 0
    other = small_spec(count=1, grid=None, random={"count": 1, "seed": 4})
    assert main(["sweep", str(write_spec(tmp_path, other)), "--out", str(out), "--quiet"]) == 2
    assert "different spec" in capsys.readouterr().err


def test_ray_engine_without_ray_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError, as without the extra
    assert main(["sweep", str(write_spec(tmp_path, small_spec())), "--out", str(tmp_path / "o"), "--engine", "ray"]) == 2
    assert "stribeck[ray]" in capsys.readouterr().err
