"""The ``stribeck`` console script: subcommands, settings errors, and a real ``serve`` that shuts
down cleanly on SIGTERM, also in the middle of a simulation."""

import concurrent.futures
import subprocess
import time

import httpx

from service.cli import build_parser, main
from tests.service.conftest import STRIBECK, LiveServer


def test_subcommands_serve_simulate_compare():
    parser = build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert {"serve", "simulate", "compare"} <= set(choices)


def test_invalid_setting_is_a_clear_exit_2(capsys, monkeypatch):
    monkeypatch.setenv("STRIBECK_PORT", "8000")  # serve writes flags into the environment; restored after
    assert main(["serve", "--port", "70000"]) == 2
    assert "STRIBECK_PORT" in capsys.readouterr().err


def test_simulate_subcommand_runs():
    completed = subprocess.run([str(STRIBECK), "simulate", "--help"], capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0 and "--duration" in completed.stdout


def test_serve_answers_and_exits_cleanly_on_sigterm():
    server = LiveServer()
    try:
        assert httpx.get(server.url + "/readyz", timeout=10).json()["status"] == "ready"
        assert httpx.get(server.url + "/docs", timeout=10).status_code == 200
        assert httpx.get(server.url + "/openapi.json", timeout=10).json()["info"]["title"] == "stribeck"
    finally:
        started = time.monotonic()
        assert server.stop() in (0, -15)  # uvicorn re-raises SIGTERM after its graceful shutdown
        assert time.monotonic() - started < 10
    assert "Traceback" not in server.output()


def test_sigterm_during_a_simulation_answers_it_and_exits():
    server = LiveServer()
    body = {"resolver": "pinv", "duration": 4000.0}  # ~3 s of work: still running at SIGTERM
    with concurrent.futures.ThreadPoolExecutor(1) as executor:
        pending = executor.submit(httpx.post, server.url + "/v1/simulate?max_points=2", json=body, timeout=60)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and "stribeck_jobs_running 1.0" not in httpx.get(server.url + "/metrics").text:
            time.sleep(0.05)
        started = time.monotonic()
        server.process.terminate()
        response = pending.result()
        assert server.process.wait(30) in (0, -15)
    # Cancelled cleanly with a 503 problem (not a dropped connection), well before the run would end.
    assert response.status_code == 503, response.text
    assert "shutting down" in response.json()["detail"]
    assert time.monotonic() - started < 5
    assert "Traceback" not in server.output()


def test_environment_configures_serve_and_workers():
    server = LiveServer(env={"STRIBECK_API_KEY": "from-env", "STRIBECK_WORKERS": "2"})
    try:
        body = {"q": [0.3] * 7}
        assert httpx.post(server.url + "/v1/kinematics", json=body).status_code == 401
        for _ in range(4):  # answered by either worker
            ok = httpx.post(server.url + "/v1/kinematics", json=body, headers={"X-API-Key": "from-env"})
            assert ok.status_code == 200
        assert httpx.get(server.url + "/healthz").status_code == 200
    finally:
        assert server.stop() in (0, -15)
    assert "from-env" not in server.output()
