"""URDF arms served over HTTP: /v1/robots reports the reduced arm, /v1/simulate runs its defaults."""

import json
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
FLOORS = [0.0035] * 7 + [0.002]  # rad/s, and m/s for the prismatic finger


@pytest.fixture(scope="module")
def urdf_client(tmp_path_factory):
    bare = tmp_path_factory.mktemp("robots") / "bare_panda.toml"
    bare.write_text(f'name = "bare_panda"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_hand"\n')
    finger = bare.parent / "panda_finger.toml"
    finger.write_text(f'name = "panda_finger"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_leftfinger"\n'
                      f'stribeck_velocity = {FLOORS}\n')
    files = [str(ROBOTS / "panda.toml"), str(ROBOTS / "ur5.toml"), str(ROBOTS / "kinova.toml"), str(bare), str(finger)]
    with TestClient(create_app(Settings(robot_files=files)), raise_server_exceptions=False) as client:
        yield client


@pytest.mark.parametrize(("name", "joints"), [
    ("panda", [f"panda_joint{i}" for i in range(1, 8)]),
    ("ur5", ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]),
])
def test_robot_reports_the_reduced_arm_and_its_urdf_limits(urdf_client, name, joints):
    info = urdf_client.get(f"/v1/robots/{name}").json()
    assert info["dof"] == len(joints) and info["joint_names"] == joints and info["source"] == "urdf"
    assert info["joint_types"] == ["revolute"] * len(joints)
    if name == "panda":
        assert info["limits"]["velocity"][0] == 2.175 and info["limits"]["position_upper"][3] == -0.0698


@pytest.mark.parametrize("name", ["panda", "ur5", "kinova"])
def test_simulate_with_only_the_robot_runs_its_default_manoeuvre(urdf_client, name):
    """Nothing but the robot: its [defaults] manoeuvre (q0, target_pose, 20 s) with the qp resolver."""
    response = urdf_client.post("/v1/simulate", json={"robot": name})
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["resolver"] == "qp" and body["summary"]["goal_reached"] is True
    assert body["scenario"]["duration"] == 20.0 and len(body["scenario"]["q0"]) == len(body["joint_names"])
    assert body["joint_units"] == ["rad/s"] * len(body["joint_names"])


def test_simulate_a_robot_without_defaults_names_the_missing_field(urdf_client):
    for resolver in ({}, {"resolver": "pinv"}):
        response = urdf_client.post("/v1/simulate", json={"robot": "bare_panda", **resolver})
        assert response.status_code == 422, response.text
        assert response.json()["errors"][0]["field"] == "q0"
        response = urdf_client.post("/v1/simulate", json={
            "robot": "bare_panda", **resolver, "q0": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]})
        assert response.status_code == 422 and response.json()["errors"][0]["field"] == "target_pose"


def test_cli_simulate_with_a_robot_file_runs_its_default_manoeuvre(tmp_path, capsys):
    from service.simulation_cli import main

    out = tmp_path / "panda.json"
    assert main(["simulate", "--robot", str(ROBOTS / "panda.toml"), "--quiet", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["summary"]["goal_reached"] is True and len(result["scenario"]["q0"]) == 7
    bare = tmp_path / "bare.toml"
    bare.write_text(f'name = "bare"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_hand"\n')
    assert main(["simulate", "--robot", str(bare), "--quiet"]) == 2
    assert "q0" in capsys.readouterr().err


def test_bad_defaults_stop_the_start_up_naming_file_and_field(tmp_path):
    from solvers.robot import RobotDescriptionError

    bad = tmp_path / "panda_bad.toml"
    text = (ROBOTS / "panda.toml").read_text().replace('urdf = "panda.urdf"', f'urdf = "{ROBOTS / "panda.urdf"}"')
    bad.write_text(text.replace("duration = 20.0", "duration = 20.0\ncontrol_period = 0.3"))
    with pytest.raises(RobotDescriptionError, match="panda_bad.toml: defaults.control_period"):
        create_app(Settings(robot_files=[str(bad)]))


def test_a_robot_with_per_joint_floors_resolves_with_them_and_says_so(urdf_client):
    info = urdf_client.get("/v1/robots/panda_finger").json()
    assert info["joint_types"] == ["revolute"] * 7 + ["prismatic"] and info["stribeck_velocity"] == FLOORS
    body = {"robot": "panda_finger", "resolver": "qp", "q": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02],
            "dq": [0.01] * 8, "twist": [0.01, -0.005, 0.0, 0.0, 0.02, 0.0]}
    response = urdf_client.post("/v1/resolve", json=body)
    assert response.status_code == 200, response.text
    answer = response.json()
    assert answer["stribeck_velocity"] == FLOORS
    assert all(abs(v) >= f * (1 - 1e-6) for v, f in zip(answer["dq"], FLOORS)) or answer["status"] != "ok"


FINGER_RUN = {"robot": "panda_finger", "q0": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02],
              "target_pose": [0.35, 0.05, 0.6, 3.14159, 0.0, 0.5], "duration": 4.0}


def test_simulate_runs_a_robot_with_per_joint_floors_with_them(urdf_client):
    """The robot's own floors by default, the finger's in m/s, and the units said per joint."""
    response = urdf_client.post("/v1/simulate?max_points=5", json=FINGER_RUN)
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["scenario"]["stribeck_velocity"] == FLOORS and body["resolver"] == "qp"
    assert body["joint_types"][-1] == "prismatic" and body["joint_units"] == ["rad/s"] * 7 + ["m/s"]
    assert len(body["summary"]["low_speed_time_s"]) == 8
    csv = urdf_client.post("/v1/simulate?format=csv&max_points=5", json=FINGER_RUN)
    header = csv.text.splitlines()[0].split(",")
    assert "dq_panda_finger_joint1_m_s" in header and "tau_panda_finger_joint1_N" in header
    assert "dq_panda_joint1_rad_s" in header
    compare = urdf_client.post("/v1/compare", json={**FINGER_RUN, "resolvers": [{"resolver": "pinv"}]})
    assert compare.status_code == 200, compare.text
    assert compare.json()["results"][0]["joint_units"] == ["rad/s"] * 7 + ["m/s"]


def test_a_scenario_floor_replaces_the_robots_and_a_wrong_length_names_the_field(urdf_client):
    one = urdf_client.post("/v1/simulate?max_points=2", json={**FINGER_RUN, "stribeck_velocity": 0.002})
    assert one.status_code == 200 and one.json()["scenario"]["stribeck_velocity"] == 0.002
    raised = [0.0035] * 7 + [0.01]
    each = urdf_client.post("/v1/simulate?max_points=2", json={**FINGER_RUN, "stribeck_velocity": raised})
    assert each.status_code == 200 and each.json()["scenario"]["stribeck_velocity"] == raised
    for bad, message in (([0.002] * 7, "8 entries"), ([0.002] * 7 + [0.0], "greater than 0")):
        response = urdf_client.post("/v1/simulate", json={**FINGER_RUN, "stribeck_velocity": bad})
        assert response.status_code == 422, response.text
        error = response.json()["errors"][0]
        assert error["field"].startswith("stribeck_velocity") and message in error["message"], error


def test_cli_runs_per_joint_floors_and_writes_units_per_joint(tmp_path, capsys):
    from service.simulation_cli import main

    finger = tmp_path / "panda_finger.toml"
    finger.write_text(f'name = "panda_finger"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_leftfinger"\n'
                      f'stribeck_velocity = {FLOORS}\n')
    run = ["simulate", "--robot", str(finger), "--q0", *map(str, FINGER_RUN["q0"]), "--target-pose",
           *map(str, FINGER_RUN["target_pose"]), "--duration", "4", "--quiet"]
    out, table = tmp_path / "run.json", tmp_path / "run.csv"
    assert main([*run, "--json", str(out), "--csv", str(table)]) in (0, 3)  # 3: ran, goal not reached in 4 s
    result = json.loads(out.read_text())
    assert result["resolver"] == "qp" and result["scenario"]["stribeck_velocity"] == FLOORS
    assert result["joint_units"][-1] == "m/s"
    assert "dq_panda_finger_joint1_m_s" in table.read_text().splitlines()[0].split(",")
    assert "m/s if prismatic" in capsys.readouterr().out
    raised = [0.0035] * 7 + [0.01]
    assert main([*run, "--stribeck-velocity", *map(str, raised), "--json", str(out)]) in (0, 3)
    assert json.loads(out.read_text())["scenario"]["stribeck_velocity"] == raised
    assert main([*run, "--stribeck-velocity", "0.01", "0.01"]) == 2
    assert "stribeck_velocity" in capsys.readouterr().err


def test_the_figure_of_per_joint_floors_plots_each_joint_over_its_own_floor(tmp_path):
    """Velocities in units of each joint's own v_s: one band |dq_i / v_s,i| < 1, the finger in m/s."""
    import io

    from service.plots import plot_run
    from solvers.model import FreeFloatingModel
    from solvers.parameters import resolver_spec
    from solvers.robot import load_robot
    from solvers.simulation import Scenario, simulate

    finger = tmp_path / "panda_finger.toml"
    finger.write_text(f'name = "panda_finger"\nurdf = "{ROBOTS / "panda.urdf"}"\nend_effector = "panda_leftfinger"\n'
                      f'stribeck_velocity = {FLOORS}\n')
    robot = load_robot(finger)
    scenario = Scenario.for_robot(robot, {k: v for k, v in FINGER_RUN.items() if k != "robot"})
    result = simulate(FreeFloatingModel(robot), scenario, resolver_spec("qp").build())
    velocity = plot_run(result, io.BytesIO()).axes[0]
    (band,) = [p for p in velocity.patches if p.get_label().startswith("|dq_i| < v_s,i")]
    assert band.get_y() == -1.0 and band.get_height() == 2.0
    assert "own v_s" in velocity.get_ylabel()
    lines = {line.get_label(): line for line in velocity.get_lines() if line.get_marker() == "."}
    assert "panda_finger_joint1 (m/s)" in lines and "panda_joint1 (rad/s)" in lines
    assert (lines["panda_finger_joint1 (m/s)"].get_ydata() == result.series["dq"][:, 7] / FLOORS[7]).all()
