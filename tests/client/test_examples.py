"""The example scripts run against a real server and do what they say, in bounded time."""

import os
import re
import subprocess
import sys
from pathlib import Path

from tests.client.conftest import API_KEY

REPO = Path(__file__).resolve().parents[2]


def run_example(name: str, *args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, str(REPO / "examples" / name), *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_resolve_loop_keeps_10_hz(keyed_server):
    done = run_example("resolve_loop.py", "--url", keyed_server.url, "--api-key", API_KEY, "--cycles", "30")
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    cycles = [line for line in lines if line.startswith("t=")]
    assert len(cycles) == 30 and all(" latency " in line for line in cycles)
    assert [float(re.match(r"t=\s*([\d.]+) s", line)[1]) for line in cycles] == [round(0.1 * k, 1) for k in range(30)]
    assert lines[-1].startswith("30 answers") and "0 without answer" in lines[-1]


def test_resolve_loop_reports_a_refused_key(keyed_server):
    done = run_example("resolve_loop.py", "--url", keyed_server.url, "--api-key", "wrong", "--cycles", "2")
    assert done.returncode == 1 and "401 Unauthorized" in done.stdout


def test_ab_compare_prints_both_resolvers_metrics(keyed_server):
    for mode in ((), ("--sync",)):
        done = run_example("ab_compare.py", "--url", keyed_server.url, "--api-key", API_KEY, "--duration", "4",
                           "--resolvers", "pinv", "qp", *mode)
        assert done.returncode == 0, done.stdout + done.stderr
        table = {line.split()[0]: line.split()[1:] for line in done.stdout.splitlines() if line.startswith(("metric", "low_"))}
        assert table["metric"][:2] == ["pinv", "qp"]
        assert all(0.0 <= float(v) <= 1.0 for v in table["low_speed_fraction"][:2])
    assert "queued job" not in done.stdout  # the --sync run asked /v1/compare


def test_ab_compare_names_the_bad_field(keyed_server):
    done = run_example("ab_compare.py", "--url", keyed_server.url, "--api-key", API_KEY, "--duration", "4",
                       "--control-period", "0.3")
    assert done.returncode == 1 and "control_period" in done.stderr


def test_stream_loop_runs_a_session_at_1_khz(keyed_server):
    done = run_example("stream_loop.py", "--url", keyed_server.url, "--api-key", API_KEY, "--cycles", "2000",
                       "--sign-policy", "preview")
    assert done.returncode == 0, done.stdout + done.stderr
    summary = done.stdout.splitlines()[-1]
    assert summary.startswith("2000 answers") and summary.endswith("0 errors"), summary
