"""A 15 s version of bench/load_test.py (the full run is 60 s): 32 connections of mixed resolve,
kinematics and simulate traffic against a uvicorn it starts on 127.0.0.1.

Held when: zero errors (transport errors, 5xx, unexpected statuses, failed resolves at regular
states), the job cap never exceeded and actually hit (429 with Retry-After), no pile-up (simulate
p99 within a few single runs), RSS flat over the steady part, and a clean exit on SIGTERM.
"""

import json

from bench.load_test import load_test


def test_fifteen_seconds_of_mixed_load_hold(capsys):
    summary, problems = load_test(duration=15.0, connections=32, simulators=4)
    with capsys.disabled():
        print("\nload:", json.dumps({k: summary[k] for k in ("requests", "errors", "p99_ms_all", "jobs_running_max",
                                                             "memory", "server_exit_code")}))
    assert problems == [], (problems, summary)
    assert summary["requests"] >= 1000, summary
    assert summary["server_exit_code"] == 0, summary  # SIGTERM: graceful drain, then status 0
