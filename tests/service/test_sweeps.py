"""/v1/sweeps: create, follow, rows in three formats, cancel, restart, bad specs."""

import io
import json
import sqlite3
import sys
import time

import pyarrow.parquet as pq
import pytest

from tests.service.conftest import make_client

TIMINGS = ("wall_time_s", "solve_time_us")
#: The /v1/sweeps routes; test_api_key_guards_every_sweep_route checks the key on each
#: (tests/service/test_security.py counts them as covered).
SWEEP_ROUTES = ("/v1/sweeps", "/v1/sweeps/{sweep_id}", "/v1/sweeps/{sweep_id}/rows", "/v1/sweeps/{sweep_id}/plots/{metric}.png")


def spec(count=2, duration=2.0, **changes):
    body = {
        "variants": [{"resolver": "pinv"}, {"resolver": "qp", "label": "slack-qp"}],
        "scenario": {"duration": duration, "control_period": 0.1},
        "random": {"count": count, "seed": 5, "goal_offset": 0.2,
                   "friction": {"coulomb": {"low": 0.5, "high": 1.5}, "sigma0": {"low": 1e4, "high": 1e5, "scale": "log"}}},
    }
    body.update(changes)
    return body


def sweeps_client(tmp_path, **settings):
    return make_client(data_dir=str(tmp_path / "data"), sweep_workers=1, **settings)


def wait_for(client, location, states=("done", "failed", "cancelled"), timeout=240, runs_done=None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = client.get(location).json()
        if status["state"] in states or (runs_done is not None and status["runs_done"] >= runs_done):
            return status
        time.sleep(0.1)
    raise AssertionError(f"sweep still {status['state']} after {timeout} s: {status}")


def test_sweep_runs_to_done_with_statistics_rows_and_plots(tmp_path):
    with sweeps_client(tmp_path) as client:
        created = client.post("/v1/sweeps", json=spec())
        assert created.status_code == 202, created.text
        location = created.headers["location"]
        assert location == f"/v1/sweeps/{created.json()['id']}"
        assert created.json()["state"] in ("queued", "running") and created.json()["runs_total"] == 4
        status = wait_for(client, location)
        assert status["state"] == "done" and status["runs_done"] == 4, status
        stats = {(s["metric"], s["a"], s["b"]): s for s in status["statistics"]}
        low = stats[("low_speed_fraction", "pinv", "slack-qp")]

        rows = client.get(f"{location}/rows").json()
        assert [r["run_index"] for r in rows] == [0, 1, 2, 3]
        # The friction drawn for a scenario is in its rows' scenario and varied values, the same for both variants.
        drawn = [r["varied"]["friction.coulomb"] for r in rows]
        assert drawn[0] == drawn[1] != drawn[2] == drawn[3] and all(0.5 <= c <= 1.5 for c in drawn)
        assert [r["scenario"]["friction"]["coulomb"] for r in rows] == drawn
        assert [r["label"] for r in rows] == ["pinv", "slack-qp"] * 2
        d = [b["summary"]["low_speed_fraction"] - a["summary"]["low_speed_fraction"] for a, b in zip(rows[::2], rows[1::2])]
        assert low["mean_difference"] == pytest.approx(sum(d) / 2) and low["n"] == 2

        # The row's scenario is a /v1/simulate body: with the variant it reruns the row exactly.
        rerun = client.post("/v1/simulate", json={**rows[1]["scenario"], "resolver": "qp"})
        assert rerun.status_code == 200, rerun.text
        summary = rerun.json()["summary"]
        assert {k: v for k, v in summary.items() if k not in TIMINGS} == \
            {k: v for k, v in rows[1]["summary"].items() if k not in TIMINGS}

        csv = client.get(status["links"]["rows_csv"].removeprefix("http://testserver"))
        assert csv.headers["content-type"].startswith("text/csv") and len(csv.text.splitlines()) == 5
        parquet = client.get(f"{location}/rows", params={"format": "parquet"})
        table = pq.read_table(io.BytesIO(parquet.content)).to_pylist()
        assert [json.loads(r["scenario"]) for r in table] == [r["scenario"] for r in rows]
        plot = client.get(f"{location}/plots/velocity_jumps.png")
        assert plot.status_code == 200 and plot.content[:4] == b"\x89PNG"
        assert client.get(f"{location}/plots/nonsense.png").status_code == 404
        assert client.get("/v1/sweeps/0123abcd").status_code == 404


@pytest.mark.parametrize("body, field", [
    (spec(grid={"stribeck_velocity": [0.003, -1.0]}), "grid.stribeck_velocity[1]"),
    (spec(variants=[{"resolver": "gpm"}, {"resolver": "gpm"}]), "variants"),
    (spec(random={"count": 0}), "random.count"),
    (spec(grid={"duration": [2.0, 2.05]}), "scenario.control_period"),
    (spec(variants=[{"resolver": "qp", "qp": {"backend": "nonsense"}}]), "variants[0]"),
    (spec(engine="spark"), "engine"),
    (spec(random={"count": 2, "friction": {"coulomb": {"low": 1.5, "high": 0.5}}}), "random.friction.coulomb"),
    (spec(random={"count": 2, "friction": {"coulomb": {"low": -1.0, "high": 0.5}}}), "random.friction.coulomb.low"),
    (spec(random={"count": 2, "friction": {"sigma1": {"low": 0.0, "high": 1.0, "scale": "log"}}}), "random.friction.sigma1"),
    (spec(random={"count": 2, "friction": {"mode": {"low": 0.0, "high": 1.0}}}), "random.friction.mode"),
    (spec(random={"count": 2, "friction": {"coulomb": {"low": 0.5, "high": 2.0}}}), "random.friction"),  # T_c > T_s
    (spec(grid={"friction.coulomb": [0.5, 1.0]}), "random.friction.coulomb"),  # drawn and gridded
    (spec(scenario={"duration": 2.0, "control_period": 0.1, "limits": {"velocity": [0.1] * 7}}), "scenario.limits"),
])
def test_bad_spec_is_422_naming_the_field(tmp_path, body, field):
    with sweeps_client(tmp_path) as client:
        response = client.post("/v1/sweeps", json=body)
    assert response.status_code == 422, response.text
    problem = response.json()
    assert any(e["field"].startswith(field) for e in problem["errors"]) or problem["detail"].startswith(field) \
        or field in problem["detail"], problem


def test_limits_are_refused_up_front_naming_the_limit(tmp_path):
    with sweeps_client(tmp_path, max_sweep_runs=10, max_sweep_control_steps=500) as client:
        too_many = client.post("/v1/sweeps", json=spec(count=6))  # 12 runs
        assert too_many.status_code == 422 and "max_sweep_runs" in too_many.json()["detail"]
        assert too_many.json()["errors"][0]["field"] == "random.count"
        too_long = client.post("/v1/sweeps", json=spec(count=4, duration=10.0))  # 8 x 100 steps
        assert too_long.status_code == 422 and "max_sweep_control_steps" in too_long.json()["detail"]
        assert not (tmp_path / "data" / "jobs.sqlite").exists() or client.get("/v1/sweeps/x").status_code == 404


def test_cancel_stops_a_running_sweep_and_keeps_its_finished_runs(tmp_path):
    with sweeps_client(tmp_path) as client:
        location = client.post("/v1/sweeps", json=spec(count=40, duration=4.0)).headers["location"]
        running = wait_for(client, location, runs_done=2)
        # While running: the ETA extrapolates the elapsed time per finished run over the runs to go.
        assert running["state"] == "running" and running["eta_seconds"] > 0, running
        elapsed = time.time() - running["started"]
        remaining = running["runs_total"] - running["runs_done"]
        assert running["eta_seconds"] == pytest.approx(elapsed / running["runs_done"] * remaining, rel=0.5)
        cancelled = client.delete(location)
        assert cancelled.status_code == 200
        status = wait_for(client, location)
        assert status["state"] == "cancelled" and 2 <= status["runs_done"] < 80
        rows = client.get(f"{location}/rows").json()
        assert len(rows) == status["runs_done"] == len({r["run_index"] for r in rows})
        assert status["statistics"] is not None  # over the finished pairs
        time.sleep(1.0)
        assert client.get(location).json()["runs_done"] == status["runs_done"]  # nothing runs on


def test_a_restarted_server_keeps_finished_sweeps_and_resumes_interrupted_ones(tmp_path):
    with sweeps_client(tmp_path) as client:
        finished = client.post("/v1/sweeps", json=spec()).headers["location"]
        before = wait_for(client, finished)
        interrupted = client.post("/v1/sweeps", json=spec(count=40, duration=6.0)).headers["location"]
        wait_for(client, interrupted, runs_done=2)
    # The first server stopped (lifespan shutdown) in the middle of the second sweep: it is queued
    # again with the runs that finished.
    with sqlite3.connect(tmp_path / "data" / "jobs.sqlite") as db:
        state, kept = db.execute("SELECT state, runs_done FROM jobs WHERE id = ?", (interrupted.split("/")[-1],)).fetchone()
    assert state == "queued" and 2 <= kept < 80
    with sweeps_client(tmp_path) as client:
        after = client.get(finished).json()
        assert after["state"] == "done" and after["statistics"] == before["statistics"]
        assert len(client.get(f"{finished}/rows").json()) == 4
        status = wait_for(client, interrupted)
        assert status["state"] == "done" and status["runs_done"] == 80
        rows = client.get(f"{interrupted}/rows").json()
        assert [r["run_index"] for r in rows] == list(range(80))


def test_engine_the_server_does_not_offer_is_422_naming_engine(tmp_path, monkeypatch):
    with sweeps_client(tmp_path, sweep_engines=["local"]) as client:
        response = client.post("/v1/sweeps", json=spec(engine="ray"))
    assert response.status_code == 422 and response.json()["errors"][0]["field"] == "engine"
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError, as without the extra
    with sweeps_client(tmp_path, sweep_engines=["local", "ray"]) as client:
        response = client.post("/v1/sweeps", json=spec(engine="ray"))
    assert response.status_code == 422 and "stribeck[ray]" in response.json()["detail"]
    assert response.json()["errors"][0]["field"] == "engine"


def test_api_key_guards_every_sweep_route(tmp_path):
    key = {"X-API-Key": "k3y-for-sweeps"}
    with sweeps_client(tmp_path, api_key=key["X-API-Key"]) as client:
        assert client.post("/v1/sweeps", json=spec(count=1)).status_code == 401
        created = client.post("/v1/sweeps", json=spec(count=1), headers=key)
        assert created.status_code == 202, created.text
        location = created.headers["location"]
        calls = [("GET", location), ("GET", f"{location}/rows"), ("GET", f"{location}/plots/velocity_jumps.png"),
                 ("DELETE", location)]
        for method, path in calls:
            refused = client.request(method, path)
            assert refused.status_code == 401 and refused.json()["errors"][0]["field"] == "Authorization"
            assert client.request(method, path, headers=key).status_code == 200, (method, path)


def test_a_rows_scenario_is_the_simulate_body_of_the_scenario_that_ran(paper_model):
    """Every scenario field the wire has survives the row: posting the row's scenario builds the
    very scenario that ran (here one far from the defaults, servo plant included)."""
    from schemas.simulation import ScenarioOverrides
    from service.sweeps import wire_scenario
    from service.translate import scenario_for
    from solvers.friction import FrictionParameters
    from solvers.simulation import Scenario
    from solvers.simulation.plants.servo import ServoParameters

    ran = Scenario(
        duration=2.0, control_period=0.05, window=(0.5, 1.5), q0=(0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7),
        base_position=(0.1, 0.2, 0.3), base_orientation=(0.0, 0.0, 0.6, 0.8), target_pose=(9.0, 0.1, 2.9, 0.1, -0.4, -1.9),
        orientation_convention="rotvec", task="position", clik_gain=2.0, stribeck_velocity=0.01,
        friction=FrictionParameters(mode="paper", coulomb=0.7, stiction=1.1, stribeck_velocity=0.02, bristle_range=0.5),
        seed=11, plant="servo", physics_step=1e-4, friction_scale=(1.0, 2.0, 0.5, 1.0, 1.0, 1.0, 3.0),
        servo=ServoParameters(bandwidth=20.0, integral_time=0.3, torque_limit=150.0, command_profile="ramp"),
    )
    body = json.loads(json.dumps(wire_scenario("paper_arm", ran.to_dict())))
    assert scenario_for(paper_model, ScenarioOverrides.model_validate(body)) == ran


def test_a_queued_sweep_cancels_at_once_and_a_sweep_the_server_cannot_run_fails(tmp_path):
    """The five states: queued (one sweep runs at a time), running, cancelled, done, and failed
    (here: resumed by a server whose limits it exceeds; its finished runs stay readable)."""
    with sweeps_client(tmp_path) as client:
        first = client.post("/v1/sweeps", json=spec(count=40, duration=4.0)).headers["location"]
        wait_for(client, first, runs_done=1)
        second = client.post("/v1/sweeps", json=spec(count=1))
        assert second.status_code == 202 and second.json()["state"] == "queued"
        assert client.get(first).json()["state"] == "running"
        cancelled = client.delete(second.headers["location"]).json()
        assert cancelled["state"] == "cancelled" and cancelled["runs_done"] == 0 and cancelled["finished"] is not None
    # The first server stopped mid-sweep: the sweep is queued again with its finished runs.
    with sweeps_client(tmp_path, max_sweep_runs=10) as client:
        status = wait_for(client, first)
        assert status["state"] == "failed" and "max_sweep_runs" in status["error"], status
        kept = client.get(f"{first}/rows").json()
        assert 1 <= len(kept) == status["runs_done"] < 80
        assert client.get(second.headers["location"]).json()["state"] == "cancelled"


def test_a_gridded_spec_survives_its_round_trip_through_the_job_store(tmp_path):
    """The stored spec is read back to draw plots and to resume: a grid (friction entries
    included, which go by their wire names) must validate again as it was written."""
    from schemas.sweeps import SweepSpec

    body = {"variants": [{"resolver": "pinv"}], "scenario": {"duration": 1.0, "control_period": 0.1},
            "grid": {"friction.coulomb": [0.8, 1.0], "clik_gain": [1.0]}}
    parsed = SweepSpec.model_validate(body)
    assert SweepSpec.model_validate(parsed.model_dump(mode="json")) == parsed
    with sweeps_client(tmp_path) as client:
        created = client.post("/v1/sweeps", json=body)
        assert created.status_code == 202, created.text
        location = created.headers["location"]
        status = wait_for(client, location)
        assert status["state"] == "done" and status["runs_done"] == 2, status
        rows = client.get(f"{location}/rows").json()
        assert sorted(r["varied"]["friction.coulomb"] for r in rows) == [0.8, 1.0]
        plot = client.get(f"{location}/plots/low_speed_fraction.png")
        assert plot.status_code == 200 and plot.content[:4] == b"\x89PNG", plot.text
