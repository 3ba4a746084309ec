"""A sweep's worker processes die with their server, and a server starting on a data directory
kills any that did not.

Before the fix, SIGKILL of a server running a sweep left its fork server, the pool's workers and
the resource tracker running: the workers hold each other's queue pipes and the fork server's
"alive" pipe, so none of them ever saw the server go.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.reliability.server import LocalServer

SPEC = {"variants": [{"resolver": "pinv"}, {"resolver": "qp"}], "scenario": {"duration": 40},
        "random": {"count": 200, "seed": 1}}


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (from /proc's parent links)."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _state(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return None


def _alive(pids) -> set[int]:
    return {pid for pid in pids if _state(pid) not in (None, "Z")}


def _start_time(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])


def test_sigkill_of_the_server_takes_its_sweep_processes_with_it(tmp_path):
    env = {"STRIBECK_DATA_DIR": str(tmp_path / "data"), "STRIBECK_SWEEP_WORKERS": "2",
           "STRIBECK_MAX_SWEEP_CONTROL_STEPS": "1000000"}  # the suite's default is smaller (tests/conftest.py)
    children: set[int] = set()
    try:
        with LocalServer(env) as server:
            created = httpx.post(server.url + "/v1/sweeps", json=SPEC, timeout=30)
            assert created.status_code == 202, created.text
            deadline = time.monotonic() + 120
            while httpx.get(server.url + created.headers["location"], timeout=30).json()["runs_done"] < 1:
                assert time.monotonic() < deadline, "the sweep never finished a run"
                time.sleep(0.2)
            children = _descendants(server.pid)
            assert len(children) >= 3, children  # the fork server, two workers (and the resource tracker)
            server.process.send_signal(signal.SIGKILL)
            server.process.wait(30)
            deadline = time.monotonic() + 10
            while _alive(children) and time.monotonic() < deadline:
                time.sleep(0.1)
        assert not _alive(children), f"left running after SIGKILL: {sorted(_alive(children))}"
        # What a restart would have killed had they stayed: the workers and their fork server.
        recorded = {int(p.name.split("-")[0]) for p in (tmp_path / "data" / "sweep-processes").iterdir()}
        assert len(recorded) >= 3 and recorded <= children
    finally:
        for pid in _alive(children):  # never leave them behind, whatever failed
            os.kill(pid, signal.SIGKILL)


def test_a_starting_server_kills_sweep_processes_whose_server_is_gone(tmp_path):
    """A recorded process (here a stand-in that would sleep for a minute) whose owner has exited is
    killed when a server starts on the data directory; one whose owner is alive is not."""
    registry = tmp_path / "data" / "sweep-processes"
    registry.mkdir(parents=True)
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True,
                          check=True)
    owner = int(gone.stdout)
    orphan = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    kept = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (registry / f"{orphan.pid}-{_start_time(orphan.pid)}").write_text(f"{owner} 1\n")
        (registry / f"{kept.pid}-{_start_time(kept.pid)}").write_text(f"{kept.pid} {_start_time(kept.pid)}\n")
        with LocalServer({"STRIBECK_DATA_DIR": str(tmp_path / "data")}):
            deadline = time.monotonic() + 10
            while orphan.poll() is None and time.monotonic() < deadline:
                time.sleep(0.1)
            assert orphan.poll() == -signal.SIGKILL
            assert kept.poll() is None
        assert sorted(p.name.split("-")[0] for p in registry.iterdir()) == [str(kept.pid)]
    finally:
        for process in (orphan, kept):
            if process.poll() is None:
                process.kill()
                process.wait()
