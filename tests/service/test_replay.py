"""The service commands what the simulator evaluates: every simulated step, replayed over the wire.

Each step of a simulated run is sent as a ground station would send it, from the run's series:
the state (``q``, ``base``), the twist handed to the resolver, theta_dot_now (``dq_now``: the
previous command on the kinematic plant, the measured rate on the servo plant) and the window
weight. ``/v1/resolve`` (here through its batch form) must answer the simulator's command to
1e-12 rad/s for every resolver without a history; ``/v1/stream``, one session per run, must do
so for the qp's ``preview`` policy too, whose plan depends on the session's history.
"""

from __future__ import annotations

import csv
import io
import json
import time

import numpy as np
import pytest

from service.resolvers import parameters_of
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.parameters.qp import KEEP_SIGNS
from solvers.simulation import Scenario, simulate
from solvers.sweep.plan import reachable_pose
from tests.service.conftest import REPO, make_client

TOLERANCE = 1e-12
#: Resolver choices as a request names them (wire blocks: the simulator builds the same resolver).
STATELESS = {
    "pinv": {"resolver": "pinv"},
    "gpm": {"resolver": "gpm"},
    "qp": {"resolver": "qp"},
    "qp-keep-signs": {"resolver": "qp", "qp": KEEP_SIGNS},
}
PREVIEW = {"resolver": "qp", "qp": {"sign_policy": "preview"}}


def _resolver(choice: dict):
    block = choice.get(choice["resolver"])
    if choice["resolver"] == "qp":
        return make_resolver("qp", QpParameters(**(block or {})))
    return make_resolver(choice["resolver"], parameters_of(choice["resolver"], None))


def _scenario(model, goal: str, plant: str, period: float) -> Scenario:
    scenario = Scenario.for_robot(model.robot, {"plant": plant, "control_period": period})
    if goal == "random":
        offsets = np.random.default_rng(7).uniform(-0.5, 0.5, model.dof)
        scenario = scenario.with_changes(target_pose=reachable_pose(model, scenario, offsets))
    return scenario


def replay_steps(result) -> list[dict]:
    """The state part of each step's request, from a run's series."""
    s = result.series
    return [{
        "q": s["q"][k].tolist(),
        "dq": s["dq_now"][k].tolist(),
        "base": {"position": s["base_position"][k].tolist(), "orientation": s["base_orientation"][k].tolist()},
        "twist": s["twist"][k].tolist(),
        "window_weight": float(s["window_weight"][k]),
    } for k in range(len(s["t"]))]


@pytest.fixture(scope="module")
def replay_client():
    # no server-side qp time limit: a step over it on a loaded machine would fall back to another backend
    with make_client(resolve_qp_time_limit_seconds=None) as client:
        yield client


def _session(scenario: Scenario) -> dict:
    return {"control_period": scenario.control_period, "stribeck_velocity": scenario.stribeck_velocity}


def _resolve_all(client, choice: dict, scenario: Scenario, steps: list[dict]) -> np.ndarray:
    answers = []
    for start in range(0, len(steps), 256):
        batch = [{**choice, **_session(scenario), **step} for step in steps[start:start + 256]]
        response = client.post("/v1/resolve/batch", json={"requests": batch})
        assert response.status_code == 200, response.text
        answers.extend(entry["dq"] for entry in response.json()["results"])
    return np.array(answers)


def _stream_all(client, choice: dict, scenario: Scenario, steps: list[dict]) -> np.ndarray:
    answers = []
    with client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps({**choice, **_session(scenario)}))
        assert "opened" in ws.receive_json()
        for start in range(0, len(steps), 256):
            ws.send_text(json.dumps({"steps": steps[start:start + 256]}))
            results = ws.receive_json()["results"]
            assert [r["k"] for r in results] == list(range(start, start + len(results)))
            answers.extend(r["dq"] for r in results)
    return np.array(answers)


CASES = [(goal, plant, period) for goal in ("paper", "random") for plant in ("kinematic", "servo")
         for period in (0.1, 0.01)]


@pytest.mark.slow
@pytest.mark.parametrize("goal,plant,period", CASES, ids=[f"{g}-{p}-{h}" for g, p, h in CASES])
def test_every_simulated_command_is_what_the_service_answers(paper_model, replay_client, goal, plant, period):
    scenario = _scenario(paper_model, goal, plant, period)
    for label, choice in {**STATELESS, "qp-preview": PREVIEW}.items():
        result = simulate(paper_model, scenario, _resolver(choice))
        steps = replay_steps(result)
        served = (_stream_all if label == "qp-preview" else _resolve_all)(replay_client, choice, scenario, steps)
        difference = np.abs(served - result.series["dq_cmd"]).max()
        assert difference <= TOLERANCE, f"{label}: largest difference {difference:.3g} rad/s"


def test_stream_gives_the_stateless_answers_for_resolvers_without_history(paper_model, replay_client):
    """The stream and /v1/resolve share the stepper: for a resolver without a history their answers
    to the same steps are equal (the default qp's paper run at 10 Hz)."""
    scenario = _scenario(paper_model, "paper", "kinematic", 0.1)
    result = simulate(paper_model, scenario, _resolver(STATELESS["qp"]))
    steps = replay_steps(result)
    stream = _stream_all(replay_client, STATELESS["qp"], scenario, steps)
    rest = _resolve_all(replay_client, STATELESS["qp"], scenario, steps)
    assert np.abs(stream - rest).max() <= TOLERANCE


ROBOT_FILES = [str(REPO / "tests" / "robots" / f"{name}.toml") for name in ("panda", "kinova", "ur5")]


def test_from_rest_the_qp_moves_the_null_space_no_faster_than_max_acceleration():
    """A ground station at rest (theta_dot_now = 0) asking for a 2 cm/s twist, then resending the
    answer as theta_dot_now, on every robot the service has: each answer of the default qp at
    control_period 0.1 moves along ker J* by at most a_max h per joint (0.05 rad/s^2 x 0.1 s)."""
    reach = QpParameters().max_acceleration * 0.1
    with make_client(robot_files=ROBOT_FILES, resolve_qp_time_limit_seconds=None) as client:
        robots = [entry["name"] for entry in client.get("/v1/robots").json()["robots"]]
        checked = 0
        for name in robots:
            model = client.app.state.robots.get(name)
            q0 = list(Scenario.for_robot(model.robot, {}).q0)
            jacobian = np.array(client.post("/v1/kinematics", json={"robot": name, "q": q0}).json()["generalized_jacobian"])
            _, singular, vt = np.linalg.svd(jacobian)
            if vt.shape[0] == len(singular):  # no null space (a 6-joint arm): nothing to bound
                continue
            normal = vt[-1]
            dq = [0.0] * model.dof
            pinv = client.post("/v1/resolve", json={"robot": name, "resolver": "pinv", "q": q0, "dq": dq,
                                                    "twist": [0.02, 0, 0, 0, 0, 0]}).json()["dq"]
            for _ in range(5):
                answer = client.post("/v1/resolve", json={"robot": name, "resolver": "qp", "q": q0, "dq": dq,
                                                          "twist": [0.02, 0, 0, 0, 0, 0], "control_period": 0.1}).json()
                assert answer["status"] != "failed", answer
                moved = abs(normal @ (np.array(answer["dq"]) - np.array(dq))) * np.abs(normal).max()
                assert moved <= reach * (1 + 1e-9), (name, moved)
                dq = answer["dq"]
            # after five calls the answer is within 5 a_max h of pinv's, per joint
            assert np.abs(np.array(dq) - np.array(pinv)).max() <= 5 * reach * (1 + 1e-9), name
            checked += 1
    assert checked >= 3  # paper_arm, paper_arm_urdf, panda at least


def test_the_csv_and_the_job_result_carry_what_a_replay_needs(replay_client):
    """The CSV names the replay columns with their units; a row of it, sent back, is its command."""
    response = replay_client.post("/v1/simulate?format=csv&max_points=100000", json={"resolver": "qp"})
    rows = list(csv.DictReader(io.StringIO(response.text)))
    header = list(rows[0])
    twist = ["twist_vx_m_s", "twist_vy_m_s", "twist_vz_m_s", "twist_wx_rad_s", "twist_wy_rad_s", "twist_wz_rad_s"]
    assert set(twist) <= set(header) and "window_weight" in header and "dq_now_joint1_rad_s" in header
    row = next(r for r in rows if 0.0 < float(r["window_weight"]) < 1.0)  # a step on the window's ramp
    joints = [f"joint{i}" for i in range(1, 8)]
    body = {"resolver": "qp", "q": [float(row[f"q_{j}_rad"]) for j in joints],
            "dq": [float(row[f"dq_now_{j}_rad_s"]) for j in joints],
            "base": {"position": [float(row[f"base_position_{a}_m"]) for a in "xyz"],
                     "orientation": [float(row[f"base_orientation_q{a}"]) for a in "xyzw"]},
            "twist": [float(row[name]) for name in twist], "window_weight": float(row["window_weight"])}
    answer = replay_client.post("/v1/resolve", json=body).json()
    assert np.abs(np.array(answer["dq"]) - [float(row[f"dq_cmd_{j}_rad_s"]) for j in joints]).max() <= TOLERANCE
    position = replay_client.post("/v1/simulate?format=csv&max_points=3", json={"resolver": "pinv", "task": "position"})
    columns = next(csv.reader(io.StringIO(position.text)))
    assert [c for c in columns if c.startswith("twist_")] == twist[:3]
    job = replay_client.post("/v1/simulate/jobs?max_points=5", json={"resolver": "pinv", "duration": 2.0}).json()
    for _ in range(200):
        status = replay_client.get(f"/v1/jobs/{job['id']}").json()
        if status["state"] == "done":
            break
        time.sleep(0.05)
    series = status["result"]["series"]
    assert {"twist", "dq_now", "window_weight"} <= set(series) and len(series["twist"][0]) == 6
