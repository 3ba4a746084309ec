"""URDF arms served over HTTP: /v1/robots reports the reduced arm, /v1/simulate runs its defaults."""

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
    response = urdf_client.post("/v1/simulate", json={"robot": name, "resolver": "gpm"})
    assert response.status_code == 200, response.text
    body = response.json()
    assert body["summary"]["goal_reached"] is True


def test_simulate_a_robot_without_defaults_names_the_missing_field(urdf_client):
    response = urdf_client.post("/v1/simulate", json={"robot": "bare_panda", "resolver": "pinv"})
    assert response.status_code == 422, response.text
    assert response.json()["errors"][0]["field"] == "q0"
    response = urdf_client.post("/v1/simulate", json={
        "robot": "bare_panda", "resolver": "pinv", "q0": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]})
    assert response.status_code == 422 and response.json()["errors"][0]["field"] == "target_pose"


def test_cli_simulate_with_a_robot_file_runs_its_default_manoeuvre(tmp_path, capsys):
    import json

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
    simulate = urdf_client.post("/v1/simulate", json={"robot": "panda_finger", "resolver": "pinv", "q0": body["q"],
                                                      "target_pose": [0.3, 0.0, 0.5, 0.0, 0.0, 0.0]})
    assert simulate.status_code == 422 and simulate.json()["errors"][0]["field"] == "stribeck_velocity"
