"""The simulate/compare commands: table, files, exit codes, and the register() hook."""

import argparse
import json

import numpy as np
import pytest

from solvers.simulation.cli import EXIT_INVALID, main, register

SHORT = ["--duration", "4", "--window", "1", "3", "--quiet"]


def test_simulate_writes_json_csv_and_png(tmp_path, capsys):
    out_json, out_csv, out_png = tmp_path / "r.json", tmp_path / "r.csv", tmp_path / "r.png"
    code = main(["simulate", "--resolver", "gpm", "--param", "lambda_=-2", *SHORT, "--json", str(out_json),
                 "--csv", str(out_csv), "--plot", str(out_png), "--max-points", "11"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "fraction below v_s" in printed and "gpm" in printed
    payload = json.loads(out_json.read_text())
    assert payload["resolver"] == "gpm" and payload["scenario"]["duration"] == 4.0
    assert len(payload["series"]["t"]) <= 12 and payload["series"]["t"][-1] == 4.0
    assert out_csv.read_text().splitlines()[0].startswith("t,q_0")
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
    path.write_text(json.dumps({"duration": 2.0, "window": [0.5, 1.5], "task": "position"}))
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
    assert parser.parse_args(["simulate"]).resolver == "pinv"


def test_robot_option_builtin_name_or_bad_path(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "--robot", "paper_arm_urdf", *SHORT, "--json", str(out)]) == 0
    assert json.loads(out.read_text())["summary"]["final_position_error"] < 0.1
    assert main(["simulate", "--robot", str(tmp_path / "missing.toml"), "--quiet"]) == EXIT_INVALID
    assert "invalid input: robot:" in capsys.readouterr().err
