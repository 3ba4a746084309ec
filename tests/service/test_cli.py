"""The ``stribeck`` console script: subcommands, settings errors, and a real ``serve`` that shuts
down cleanly on SIGTERM, also in the middle of a simulation."""

import concurrent.futures
import shutil
import subprocess
import time
from pathlib import Path

import httpx
from prometheus_client import CollectorRegistry
from prometheus_client.multiprocess import MultiProcessCollector

from service.cli import build_parser, main
from tests.service.conftest import STRIBECK, LiveServer


def test_subcommands_serve_simulate_compare():
    parser = build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert {"serve", "simulate", "compare"} <= set(choices)


def test_invalid_setting_is_a_clear_exit_2_naming_the_flag(capsys, monkeypatch):
    monkeypatch.setenv("STRIBECK_PORT", "8000")  # serve writes flags into the environment; restored after
    assert main(["serve", "--port", "70000"]) == 2
    err = capsys.readouterr().err
    assert "stribeck serve: --port:" in err and "STRIBECK_PORT" not in err


def test_invalid_environment_setting_names_the_variable(capsys, monkeypatch):
    monkeypatch.setenv("STRIBECK_PORT", "70000")
    assert main(["serve"]) == 2
    assert "stribeck serve: STRIBECK_PORT:" in capsys.readouterr().err


def test_missing_metrics_directory_is_a_clear_exit_2(capsys, monkeypatch, tmp_path):
    monkeypatch.setenv("STRIBECK_WORKERS", "1")  # serve writes --workers into the environment; restored after
    monkeypatch.setenv("PROMETHEUS_MULTIPROC_DIR", str(tmp_path / "absent"))
    assert main(["serve", "--workers", "2"]) == 2
    assert "PROMETHEUS_MULTIPROC_DIR" in capsys.readouterr().err


def test_empty_metrics_directory_is_a_clear_exit_2(capsys, monkeypatch):
    monkeypatch.setenv("PROMETHEUS_MULTIPROC_DIR", "")  # prometheus_client would write into the cwd
    assert main(["serve"]) == 2
    assert "PROMETHEUS_MULTIPROC_DIR" in capsys.readouterr().err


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
        assert server.stop() == 0  # a stop that was asked for: status 0 after the drain
        assert time.monotonic() - started < 10
    assert "Traceback" not in server.output()


def test_sigterm_during_a_simulation_answers_it_and_exits():
    server = LiveServer()
    body = {"resolver": "pinv", "duration": 4000.0, "control_period": 0.025}  # 160,000 steps, ~3 s: running at SIGTERM
    with concurrent.futures.ThreadPoolExecutor(1) as executor:
        pending = executor.submit(httpx.post, server.url + "/v1/simulate?max_points=2", json=body, timeout=60)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and "stribeck_jobs_running 1.0" not in httpx.get(server.url + "/metrics").text:
            time.sleep(0.05)
        started = time.monotonic()
        server.process.terminate()
        response = pending.result()
        assert server.process.wait(30) == 0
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
        assert server.stop() == 0
    assert "from-env" not in server.output()


def _sample(metrics_text: str, name: str, labels: str) -> float:
    prefix = f"{name}{{{labels}}} "
    line = next((line for line in metrics_text.splitlines() if line.startswith(prefix)), None)
    return float(line[len(prefix):]) if line is not None else 0.0


def _resolves_per_worker(metrics_dir: Path, scratch: Path) -> dict[str, float]:
    """pinv resolutions counted by each worker, read from that worker's own counter file alone."""
    counts = {}
    for path in metrics_dir.glob("counter_*.db"):
        pid = path.stem.rsplit("_", 1)[1]
        alone = scratch / pid
        alone.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, alone / path.name)
        registry = CollectorRegistry()
        MultiProcessCollector(registry, path=str(alone))
        counts[pid] = registry.get_sample_value("stribeck_resolutions_total", {"resolver": "pinv", "status": "ok"}) or 0.0
    return counts


def test_workers_answer_metrics_for_all_of_them(tmp_path):
    """With two workers a scrape reaches either one; each must report both workers' counts."""
    temporary = tmp_path / "tmp"  # serve's TMPDIR: its metrics directory appears (and goes) here
    temporary.mkdir()
    server = LiveServer(env={"STRIBECK_WORKERS": "2", "TMPDIR": str(temporary)})
    body = {"resolver": "pinv", "q": [0.3] * 7, "dq": [0.01] * 7, "twist": [0.01, 0, 0, 0, 0, 0]}
    try:
        (metrics_dir,) = temporary.glob("stribeck-metrics-*")  # made by serve for N > 1
        # Fresh connections (no client), so the workers take turns at random; go on until each
        # worker's own file shows resolves it answered (the second may still be starting).
        sent, deadline = 0, time.monotonic() + 60
        while True:
            assert httpx.post(server.url + "/v1/resolve", json=body, timeout=10).status_code == 200
            sent += 1
            per_worker = _resolves_per_worker(metrics_dir, tmp_path / "scratch")
            if sum(count > 0 for count in per_worker.values()) >= 2 or time.monotonic() > deadline:
                break
        assert sum(count > 0 for count in per_worker.values()) == 2, f"one worker answered all {sent} resolves"
        assert sum(per_worker.values()) == sent
        labels = 'endpoint="/v1/resolve",method="POST",status="200"'
        for _ in range(8):  # each scrape lands on either worker
            text = httpx.get(server.url + "/metrics", timeout=10).text
            # Counted before the answer is sent, so every one is in by now.
            assert _sample(text, "stribeck_resolutions_total", 'resolver="pinv",status="ok"') == sent
            # Counted after the answer's last byte (the middleware's finally): allow that moment.
            settle = time.monotonic() + 5
            while _sample(text, "stribeck_http_requests_total", labels) < sent and time.monotonic() < settle:
                time.sleep(0.05)
                text = httpx.get(server.url + "/metrics", timeout=10).text
            assert _sample(text, "stribeck_http_requests_total", labels) == sent
            assert _sample(text, "stribeck_http_request_duration_seconds_count", 'endpoint="/v1/resolve"') == sent
    finally:
        assert server.stop() == 0
    assert not list(temporary.glob("stribeck-metrics-*")), "serve left its metrics directory behind"
    assert "Traceback" not in server.output()
