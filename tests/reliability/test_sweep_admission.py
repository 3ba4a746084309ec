"""Cheap checks before costly ones on POST /v1/sweeps: a full queue is refused before any grid point
is checked; at most STRIBECK_MAX_SWEEP_VALIDATIONS specs are checked point by point at once (one
more is 429 at once); the status routes (GET and DELETE of a job, rows) stay fast meanwhile.

Before the fix each grid point was checked (~0.3 ms) before the queue bound, in the 40 threads the
status routes use: here the 20,000-point spec cost 7.3 s of server CPU before its 429, and GET +
DELETE of a job took up to 2.4 s during the eight concurrent 4,000-point POSTs.
"""

from __future__ import annotations

import concurrent.futures
import os
import time
from pathlib import Path

import httpx

from tests.reliability.server import LocalServer

#: 4,000 grid points; the last duration does not divide by the control period, so a spec is
#: checked to its very end before its 422.
DURATIONS = [float(d) for d in range(1, 1000)] + [999.95]
REFUSED_AT_THE_END = {"variants": [{"resolver": "pinv"}, {"resolver": "qp"}], "scenario": {"control_period": 0.1},
                      "grid": {"duration": DURATIONS, "clik_gain": [1.0, 2.0, 3.0, 4.0]}}
#: 20,000 grid points, every one valid.
HUGE = {"variants": [{"resolver": "pinv"}], "grid": {"duration": [float(d) for d in range(1, 1001)],
                                                    "clik_gain": [0.5 + 0.1 * i for i in range(20)]}}
LONG_SWEEP = {"variants": [{"resolver": "pinv"}, {"resolver": "qp"}], "scenario": {"duration": 40},
              "random": {"count": 100, "seed": 2}}
ENV = {"STRIBECK_MAX_SWEEP_RUNS": "100000", "STRIBECK_MAX_SWEEP_CONTROL_STEPS": "10000000000",
       "STRIBECK_MAX_QUEUED_JOBS": "1", "STRIBECK_SWEEP_WORKERS": "1"}


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_a_full_queue_refuses_a_huge_spec_before_checking_its_points(tmp_path):
    with LocalServer({**ENV, "STRIBECK_DATA_DIR": str(tmp_path / "data")}) as server:
        running = httpx.post(server.url + "/v1/sweeps", json=LONG_SWEEP, timeout=30)
        waiting = httpx.post(server.url + "/v1/sweeps", json=LONG_SWEEP, timeout=30)
        assert running.status_code == waiting.status_code == 202, (running.text, waiting.text)
        cpu = _cpu_seconds(server.pid)
        started = time.monotonic()
        refused = httpx.post(server.url + "/v1/sweeps", json=HUGE, timeout=60)
        elapsed, spent = time.monotonic() - started, _cpu_seconds(server.pid) - cpu
        assert refused.status_code == 429, refused.text
        assert refused.json()["errors"][0]["type"] == "queue_full" and refused.headers["retry-after"]
        # 20,000 points checked would be ~6 s of CPU; parsing the 200 kB body is all that is left.
        assert spent < 1.0 and elapsed < 3.0, (spent, elapsed)
        # Links are never built from the Host header (a client could make them point anywhere).
        assert running.json()["links"]["self"] == f"/v1/sweeps/{running.json()['id']}"
        forged = httpx.get(server.url + running.headers["location"], headers={"Host": "evil.example"}).json()
        assert "evil.example" not in str(forged["links"])
        httpx.delete(server.url + running.headers["location"])
        httpx.delete(server.url + waiting.headers["location"])


def test_concurrent_costly_specs_are_bounded_and_status_routes_stay_fast(tmp_path):
    with LocalServer({**ENV, "STRIBECK_MAX_QUEUED_JOBS": "16", "STRIBECK_DATA_DIR": str(tmp_path / "data")}) as server:
        job = httpx.post(server.url + "/v1/simulate/jobs", json={"resolver": "pinv", "duration": 1.0}).json()["id"]
        with concurrent.futures.ThreadPoolExecutor(8) as pool:
            posts = [pool.submit(httpx.post, server.url + "/v1/sweeps", json=REFUSED_AT_THE_END, timeout=120)
                     for _ in range(8)]
            latencies = []
            while not all(post.done() for post in posts):
                started = time.monotonic()
                assert httpx.get(f"{server.url}/v1/jobs/{job}", timeout=60).status_code == 200
                assert httpx.delete(f"{server.url}/v1/jobs/{job}", timeout=60).status_code == 200
                latencies.append(time.monotonic() - started)
                time.sleep(0.05)
            answers = [post.result() for post in posts]
    print(f"\nGET + DELETE beside eight costly POSTs: {len(latencies)} pairs, max {max(latencies):.3f} s")
    assert latencies and max(latencies) < 1.0, f"GET + DELETE took up to {max(latencies):.2f} s"
    kinds = sorted(answer.json()["errors"][0]["type"] for answer in answers)
    # One spec checked to its end (its 422 names the field and the point); the others refused at
    # once while it was being checked (default bound: one at a time), or checked after it.
    assert set(kinds) <= {"invalid_scenario", "too_many_validations"} and "too_many_validations" in kinds, kinds
    checked = [a for a in answers if a.status_code == 422]
    assert checked and all(a.json()["errors"][0]["field"] == "scenario.control_period" for a in checked)
    assert all(a.headers["retry-after"] for a in answers if a.status_code == 429)
