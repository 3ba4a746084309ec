"""The simulate/compare commands: table, files, exit codes, and the register() hook."""

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from service.simulation_cli import EXIT_GOAL_NOT_REACHED, EXIT_INVALID, main, register
from tests.service.conftest import REPO, STRIBECK

#: 4 s to a goal 0.4 m from the start pose: within the paper arm's joint limits (the paper's goal
#: in 4 s would need ~10x its 10 deg/s speed limit, and end metres short: exit 3).
SHORT = ["--duration", "4", "--window", "1", "3", "--target-pose", "7.5", "5.0", "7.2", "2.4", "0.3", "2.1", "--quiet"]


def test_simulate_writes_json_csv_and_png(tmp_path, capsys):
    out_json, out_csv, out_png = tmp_path / "r.json", tmp_path / "r.csv", tmp_path / "r.png"
    code = main(["simulate", "--resolver", "gpm", "--param", "lambda=-2", *SHORT, "--json", str(out_json),
                 "--csv", str(out_csv), "--plot", str(out_png), "--max-points", "11"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "fraction below v_s" in printed and "gpm" in printed
    payload = json.loads(out_json.read_text())
    assert payload["resolver"] == "gpm" and payload["scenario"]["duration"] == 4.0
    assert len(payload["series"]["t"]) <= 12 and payload["series"]["t"][-1] == 4.0
    header = out_csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t_s", "q_joint1_rad"] and "dq_joint7_rad_s" in header and "tau_joint3_N_m" in header
    assert out_png.read_bytes()[:4] == b"\x89PNG"


def test_compare_markdown_table_and_one_csv_per_resolver(tmp_path, capsys):
    code = main(["compare", "--resolvers", "pinv", "gpm", *SHORT, "--friction", "paper", "--seed", "3",
                 "--markdown", "--csv", str(tmp_path / "s.csv"), "--json", str(tmp_path / "all.json")])
    assert code == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("|")]
    assert lines[0].split("|")[2].strip() == "pinv" and lines[0].split("|")[3].strip() == "gpm"
    assert any(line.startswith("| fraction below v_s") for line in lines)
    assert (tmp_path / "s-pinv.csv").exists() and (tmp_path / "s-gpm.csv").exists()
    payload = json.loads((tmp_path / "all.json").read_text())
    assert [p["resolver"] for p in payload] == ["pinv", "gpm"]
    assert payload[0]["scenario"]["friction"]["mode"] == "paper" and payload[0]["scenario"]["seed"] == 3


@pytest.mark.parametrize("argv,field", [
    (["simulate", "--control-period", "0.3"], "control_period"),
    (["simulate", "--friction-param", "sigma0=-1"], "friction.sigma0"),
    (["simulate", "--friction-param", "sigma0"], "friction"),
    (["simulate", "--resolver", "newton"], "resolver"),
    (["simulate", "--param", "no_such=1"], "param"),
    (["simulate", "--q0", "0", "0"], "q0"),
])
def test_bad_input_exits_2_naming_the_field(argv, field, capsys):
    assert main([*argv, "--quiet"]) == EXIT_INVALID
    assert f"invalid input: {field}:" in capsys.readouterr().err


def test_scenario_file_then_options(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"duration": 2.0, "window": [0.5, 1.5], "task": "position",
                                "target_pose": [7.6, 5.2, 7.3, 0.0, 0.0, 0.0]}))
    out = tmp_path / "r.json"
    assert main(["simulate", "--scenario", str(path), "--clik-gain", "2", "--quiet", "--json", str(out)]) == 0
    scenario = json.loads(out.read_text())["scenario"]
    assert scenario["duration"] == 2.0 and scenario["task"] == "position" and scenario["clik_gain"] == 2.0
    assert np.allclose(scenario["q0"], np.deg2rad([-50, -170, 150, -60, 130, 170, 0]))


def test_register_adds_both_subcommands_with_a_runner():
    parser = argparse.ArgumentParser(prog="stribeck")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["compare", "--resolvers", "pinv", "--duration", "1", "--window", "0", "1"])
    assert args.command == "compare" and callable(args.func)
    assert parser.parse_args(["simulate"]).resolver == "qp"  # as POST /v1/simulate without resolver


def test_robot_option_builtin_name_or_bad_path(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "--robot", "paper_arm_urdf", *SHORT, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["summary"]["final_position_error"] < 0.1
    assert main(["simulate", "--robot", str(tmp_path / "missing.toml"), "--quiet"]) == EXIT_INVALID
    assert "invalid input: robot:" in capsys.readouterr().err


def test_a_run_that_ends_short_of_its_goal_exits_3_and_says_by_how_much(tmp_path, capsys):
    """The paper's goal in 4 s: the joints' 10 deg/s limit holds the arm back, metres short."""
    out = tmp_path / "r.json"
    code = main(["simulate", "--resolver", "pinv", "--duration", "4", "--window", "1", "3", "--quiet", "--json", str(out)])
    assert code == EXIT_GOAL_NOT_REACHED
    err = capsys.readouterr().err
    summary = json.loads(out.read_text())["summary"]  # the outputs are written all the same
    assert summary["goal_reached"] is False and summary["final_position_error"] > 1.0
    assert "goal not reached: pinv ends" in err and f"{summary['final_position_error']:.3g} m" in err
    assert sum(summary["limit_time_s"]) > 0.0


# -- parity with the HTTP API -------------------------------------------------------------------


def test_param_uses_the_wire_names_and_the_wire_checks(capsys):
    from service.simulation_cli import build_resolver, compare_entry

    assert build_resolver(compare_entry("gpm", {"lambda": -2, "factor": "sun"})).parameters.lambda_ == -2.0
    assert build_resolver(compare_entry("qp", {"margin": 0.2})).parameters.margin == 0.2
    assert main(["simulate", "--param", "preview.horizon=0.01", "--quiet"]) == EXIT_INVALID
    assert "preview.horizon" in capsys.readouterr().err
    # the wire's bounds, not only the solver's: |lambda| <= 1e3 on the wire
    assert main(["simulate", "--resolver", "gpm", "--param", "lambda=5000", "--quiet"]) == EXIT_INVALID
    assert "invalid input: param: gpm lambda:" in capsys.readouterr().err
    assert main(["simulate", "--resolver", "pinv", "--param", "lambda=1", "--quiet"]) == EXIT_INVALID
    assert "pinv has no parameters" in capsys.readouterr().err
    assert main(["simulate", "--resolver", "gpm", "--param", "lamda=1", "--quiet"]) == EXIT_INVALID
    assert "gpm has no parameter 'lamda'" in capsys.readouterr().err


def test_compare_variants_with_params_and_labels(tmp_path, capsys):
    out_json = tmp_path / "all.json"
    code = main(["compare", "--resolver", "gpm", "--label", "paper", "--resolver", "gpm", "--param", "lambda=-3",
                 "--label", "strong", "--resolver", "pinv", *SHORT, "--markdown", "--csv", str(tmp_path / "s.csv"),
                 "--json", str(out_json)])
    assert code == 0, capsys.readouterr().err
    header = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("|"))
    assert [cell.strip() for cell in header.strip("|").split("|")][1:] == ["paper", "strong", "pinv"]
    assert all((tmp_path / f"s-{label}.csv").exists() for label in ("paper", "strong", "pinv"))
    runs = json.loads(out_json.read_text())
    assert [run["label"] for run in runs] == ["paper", "strong", "pinv"]
    # the two gpm variants really ran with different lambda: their joint velocities differ
    assert runs[0]["series"]["dq"] != runs[1]["series"]["dq"]


def test_compare_repeated_resolver_is_told_apart_as_over_http(capsys):
    assert main(["compare", "--resolvers", "pinv", "pinv", *SHORT, "--markdown"]) == 0
    header = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("|"))
    assert [cell.strip() for cell in header.strip("|").split("|")][1:] == ["pinv", "pinv#2"]


def test_compare_param_needs_a_resolver_before_it(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["compare", "--param", "lambda=-2", "--quiet"])
    assert exit_info.value.code == 2
    assert "--param applies to the --resolver before it" in capsys.readouterr().err


def test_unknown_robot_lists_the_known_ones(capsys):
    assert main(["simulate", "--robot", "paper-arm", "--quiet"]) == EXIT_INVALID
    err = capsys.readouterr().err
    assert "unknown robot 'paper-arm'" in err and "paper_arm" in err and "paper_arm_urdf" in err


@pytest.mark.parametrize("flag", ["--json", "--csv", "--plot"])
def test_output_paths_are_checked_before_the_run(flag, tmp_path, capsys, monkeypatch):
    import service.simulation_cli as cli

    def no_run(*args, **kwargs):
        raise AssertionError("the run started although an output path cannot be written")

    monkeypatch.setattr(cli, "compare", no_run)
    missing = tmp_path / "no-such-directory" / "out.file"
    assert main(["simulate", *SHORT, flag, str(missing)]) == EXIT_INVALID
    assert f"invalid input: {flag}: cannot write {missing}" in capsys.readouterr().err
    assert main(["simulate", *SHORT, flag, str(tmp_path)]) == EXIT_INVALID
    assert "is a directory" in capsys.readouterr().err


def test_a_duration_alone_scales_the_window_as_over_http(tmp_path, client):
    out = tmp_path / "r.json"
    assert main(["simulate", "--duration", "20", "--quiet", "--json", str(out), "--max-points", "2"]) == 0
    over_cli = json.loads(out.read_text())["scenario"]
    response = client.post("/v1/simulate?max_points=2", json={"resolver": "pinv", "duration": 20})
    assert response.status_code == 200, response.text
    over_http = response.json()["scenario"]
    assert over_cli["window"] == over_http["window"] == [1.5, 18.5]  # [3, 37] of 40 s, at the same place
    assert over_cli == over_http


def test_version_flag():
    from service.version import package_version

    version = package_version()
    assert version != "unknown"  # the test set-up installs the project
    for command in ([str(STRIBECK), "--version"], [sys.executable, "-m", "service.simulation_cli", "--version"]):
        completed = subprocess.run(command, capture_output=True, text=True, timeout=60, cwd=REPO)
        assert completed.returncode == 0 and completed.stdout.split()[-1] == version


@pytest.mark.parametrize("argv", [["--help"], ["serve", "--help"], ["simulate", "--help"], ["compare", "--help"]])
def test_help_is_plain_text(argv):
    completed = subprocess.run([str(STRIBECK), *argv], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0 and "usage: stribeck" in completed.stdout
    for markup in ("``", ":mod:", ":class:", ":func:", ":meth:"):
        assert markup not in completed.stdout, f"raw reST {markup!r} in stribeck {' '.join(argv)}"


def test_band_prints_the_share_below_v_s_against_the_floor(capsys):
    code = main(["band", "--resolver", "pinv", *SHORT, "--markdown"])
    assert code == 0
    printed = capsys.readouterr().out
    lines = [line for line in printed.splitlines() if line.startswith("|")]
    assert len(lines) == 2 + 3  # header, rule, and the three band rows only
    assert "fraction below v_s" in printed and "no band-free theta_dot" in printed
    assert "torque" not in printed
