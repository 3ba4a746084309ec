"""``stribeck plan``: the plan's table beside pinv's, the passes, the files, the exit statuses."""

import json
import subprocess

import numpy as np
import pytest

from service.simulation_cli import EXIT_INVALID, main
from solvers.planning import Plan
from tests.service.conftest import REPO, STRIBECK

#: 6 s to a goal near the start (the goal of tests/service/test_plans.py, rounded), a small search.
SHORT = ["--duration", "6", "--target-pose", "7.9667", "3.8011", "6.3150", "2.7659", "0.2431", "2.2813",
         "--beam-width", "8", "--grid", "3", "--passes", "2", "--quiet"]


def test_plan_prints_pinv_and_the_plan_and_writes_the_plan_and_its_run(tmp_path, capsys):
    out_json, out_csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    code = main(["plan", *SHORT, "--markdown", "--json", str(out_json), "--csv", str(out_csv)])
    assert code in (0, 3)  # 3: the goal is reported missed (the run still wrote its files)
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("|")]
    assert lines[0].split("|")[2].strip() == "pinv" and lines[0].split("|")[3].strip() == "plan"
    assert any(line.startswith("| pass | price") for line in lines)
    plan = Plan.from_dict(json.loads(out_json.read_text()))
    assert plan.scenario.duration == 6.0 and plan.search.beam_width == 8
    header = out_csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t_s", "q_joint1_rad"] and "tau_joint3_N_m" in header
    column = header.index("dq_cmd_joint2_rad_s")
    written = [float(line.split(",")[column]) for line in out_csv.read_text().splitlines()[1:]]
    assert np.abs(np.array(written) - plan.commands[:, 1]).max() < 1e-12


@pytest.mark.parametrize("argv,field", [
    (["--beam-width", "0"], "--beam-width"),
    (["--grid", "10"], "--grid"),
    (["--torque-ratio", "0.5"], "--torque-ratio"),
    (["--max-acceleration", "0"], "max_acceleration"),
    (["--task", "position"], "task"),
    (["--control-period", "0.001"], "duration"),
])
def test_bad_plan_input_exits_2_naming_the_field(argv, field, capsys):
    assert main(["plan", *argv, "--quiet"]) == EXIT_INVALID
    assert f"invalid input: {field}:" in capsys.readouterr().err


def test_stribeck_plan_is_a_command_of_the_entry_point():
    out = subprocess.run([str(STRIBECK), "plan", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and "--beam-width" in out.stdout
