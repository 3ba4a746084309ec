"""``stribeck simulate|compare --plant servo``: the flag and the servo options reach the scenario."""

import json

from service.simulation_cli import main


def test_simulate_on_the_servo_plant_from_the_cli(tmp_path, capsys):
    out = tmp_path / "run.json"
    status = main(["simulate", "--resolver", "pinv", "--duration", "2", "--plant", "servo", "--physics-step", "1e-4",
                   "--servo-param", "bandwidth=40", "--servo-param", "command_profile=ramp", "--json", str(out), "--quiet"])
    # The paper's 9.5 m goal in 2 s is far beyond the arm's 10 deg/s joints: the run is written,
    # and the CLI says the goal was missed (exit 3).
    assert status == 3 and "goal not reached" in capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["scenario"]["plant"] == "servo" and data["scenario"]["physics_step"] == 1e-4
    assert data["scenario"]["servo"]["bandwidth"] == 40 and data["scenario"]["servo"]["command_profile"] == "ramp"
    assert "stick_events" in data["summary"] and "dq_cmd" in data["series"]


def test_a_bad_servo_parameter_is_exit_2_naming_it(capsys):
    assert main(["simulate", "--duration", "2", "--plant", "servo", "--servo-param", "bandwidth=-3", "--quiet"]) == 2
    assert "servo.bandwidth" in capsys.readouterr().err
