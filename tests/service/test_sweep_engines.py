"""The local and Ray engines run the same rows, run for run (a local Ray with 2 CPUs), directly and
through ``POST /v1/sweeps``; a Ray sweep leaves no Ray process behind.

Ray is in the ``ray`` extra, which ``make test`` installs: these tests import it plainly, so without
it they fail (they are not skipped).
"""

import os
import time
from pathlib import Path

import pytest

from schemas.sweeps import SweepSpec
from service.robots import RobotRegistry
from service.sweep_engines import LocalEngine, RayEngine, batches
from service.sweeps import plan_for
from tests.service.conftest import make_client

TIMINGS = ("wall_time_s", "solve_time_us")


def motion(results):
    """Results by run index, without the entries that time the machine."""
    out = {}
    for r in results:
        assert r["run_index"] not in out  # each run once
        out[r["run_index"]] = {**r, "summary": {k: v for k, v in r["summary"].items() if k not in TIMINGS}}
    return out


def descendants() -> dict[int, str]:
    """pid -> command line of every live descendant of this process (from /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if fields[0] != "Z":  # a zombie has exited already
                parents[int(entry.name)] = int(fields[1])
    children: dict[int, list[int]] = {}
    for pid, ppid in parents.items():
        children.setdefault(ppid, []).append(pid)
    out, todo = {}, list(children.get(os.getpid(), []))
    while todo:
        pid = todo.pop()
        try:
            out[pid] = (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        todo.extend(children.get(pid, []))
    return out


def ray_processes() -> dict[int, str]:
    """Descendants that belong to Ray: its binaries and scripts (GCS, raylet, monitors, agents) run
    from the ray package, its workers retitle themselves ``ray::...``. (Other processes may carry
    Ray's directories in their arguments, e.g. a fork server's sys.path: only the program counts.)"""
    def ray_program(cmd: str) -> bool:
        parts = cmd.split() or [""]
        script = next((part for part in parts[1:] if not part.startswith("-")), "")  # python [-u] SCRIPT
        return cmd.startswith("ray::") or "/ray/" in parts[0] or "/ray/" in script
    return {pid: cmd for pid, cmd in descendants().items() if ray_program(cmd)}


def assert_no_ray_left(timeout: float = 30.0) -> None:
    """Ray's shutdown kills its processes asynchronously: wait for them, bounded."""
    deadline = time.monotonic() + timeout
    while (left := ray_processes()) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not left, f"Ray processes left behind: {left}"


@pytest.fixture(scope="module")
def plan():
    spec = SweepSpec.model_validate({
        "variants": [{"resolver": "pinv"}, {"resolver": "gpm"}, {"resolver": "qp"}],
        "scenario": {"duration": 2.0, "control_period": 0.1},
        "grid": {"stribeck_velocity": [0.0035, 0.01]},
        "random": {"count": 2, "seed": 9, "goal_offset": 0.25, "friction": {"coulomb": {"low": 0.5, "high": 1.5}}},
    })
    return plan_for(spec, RobotRegistry("paper_arm").get)


def test_batches_cover_every_index_once():
    assert batches([4, 5, 6, 7, 8], 2) == [[4, 5], [6, 7], [8]]


def test_a_busy_caller_gets_the_batches_that_finished_meanwhile_in_one_list(plan):
    """The local engine hands back every batch finished while its caller was busy (committing a
    row, say) as one list, each run once: a driver that falls behind catches up one transaction
    at a time instead of one per batch."""
    indices = list(range(plan.runs_total))
    sizes, seen = [], []
    for results in LocalEngine(2).run(plan, indices, batch_size=1):
        sizes.append(len(results))
        seen.extend(r["run_index"] for r in results)
        if len(sizes) == 1:
            time.sleep(3.0)  # the two workers finish the batches in flight (four) meanwhile
    assert sorted(seen) == indices
    assert max(sizes) > 1, sizes


@pytest.mark.timeout(400)
def test_local_and_ray_engines_give_identical_rows(plan):
    import ray  # the ray extra (make test installs it)

    indices = list(range(plan.runs_total))
    local = [r for batch in LocalEngine(2).run(plan, indices, batch_size=2) for r in batch]
    try:
        remote = [r for batch in RayEngine(2).run(plan, indices, batch_size=3) for r in batch]
    finally:
        if ray.is_initialized():
            ray.shutdown()
    assert not ray.is_initialized()  # the engine shut down the instance it started
    assert_no_ray_left()
    assert len(local) == len(remote) == plan.runs_total == 12
    assert motion(local) == motion(remote)
    assert all(r["error"] is None for r in local)


@pytest.mark.timeout(600)
def test_a_ray_sweep_over_http_gives_the_local_rows(tmp_path):
    import ray  # the ray extra (make test installs it)

    body = {
        "variants": [{"resolver": "pinv"}, {"resolver": "qp"}],
        "scenario": {"duration": 2.0, "control_period": 0.1},
        "random": {"count": 2, "seed": 4, "goal_offset": 0.2, "friction": {"sigma2": {"low": 0.1, "high": 1.0}}},
    }
    statuses, rows = {}, {}
    try:
        with make_client(data_dir=str(tmp_path / "data"), sweep_workers=2, sweep_engines=["local", "ray"]) as client:
            for engine in ("ray", "local"):
                created = client.post("/v1/sweeps", json={**body, "engine": engine})
                assert created.status_code == 202, created.text
                location = created.headers["location"]
                deadline = time.monotonic() + 400
                while (status := client.get(location).json())["state"] not in ("done", "failed", "cancelled"):
                    assert time.monotonic() < deadline, status
                    time.sleep(0.2)
                statuses[engine] = status
                rows[engine] = client.get(f"{location}/rows").json()
    finally:
        if ray.is_initialized():  # only when the engine failed to: the assertion below says so
            ray.shutdown()
    assert statuses["ray"]["state"] == "done" and statuses["ray"]["engine"] == "ray", statuses["ray"]
    assert statuses["ray"]["runs_done"] == statuses["ray"]["runs_total"] == 4
    assert motion(rows["ray"]) == motion(rows["local"])
    assert statuses["ray"]["statistics"] == statuses["local"]["statistics"]  # no timing among the metrics
    assert not ray.is_initialized()  # the server's engine shut down the instance it started
    assert_no_ray_left()


@pytest.mark.timeout(400)
def test_ray_on_an_existing_cluster_gives_the_local_rows_and_leaves_the_cluster_up(plan):
    """A cluster started with `ray start` (as an operator's would be): a sweep given its address
    runs there and leaves it running; a sweep given no address still starts (and stops) its own
    instance rather than joining that cluster."""
    import socket
    import subprocess
    import sys

    import ray

    ray_cli = Path(sys.executable).with_name("ray")
    with socket.socket() as probe:  # a free port for the cluster's GCS
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    env.pop("RAY_ADDRESS", None)
    started = subprocess.run([str(ray_cli), "start", "--head", "--num-cpus", "2", "--port", str(port),
                              "--include-dashboard", "false"],  # Ray's default temp dir, as `ray start` leaves it
                             env=env, capture_output=True, text=True, timeout=180)
    assert started.returncode == 0, started.stdout + started.stderr
    address = f"127.0.0.1:{port}"
    try:
        indices = list(range(plan.runs_total))
        on_cluster = [r for batch in RayEngine(2, address=address).run(plan, indices, batch_size=2) for r in batch]
        assert not ray.is_initialized()  # the driver disconnected ...
        up = subprocess.run([str(ray_cli), "status", "--address", address], env=env, capture_output=True, text=True,
                            timeout=60)
        assert up.returncode == 0, up.stdout + up.stderr  # ... and the cluster is still there
        own = [r for batch in RayEngine(2).run(plan, indices, batch_size=3) for r in batch]
        assert not ray.is_initialized()
        local = [r for batch in LocalEngine(2).run(plan, indices, batch_size=4) for r in batch]
    finally:
        if ray.is_initialized():
            ray.shutdown()
        subprocess.run([str(ray_cli), "stop", "--force"], env=env, capture_output=True, timeout=120)
    assert motion(on_cluster) == motion(own) == motion(local)
    assert len(on_cluster) == plan.runs_total
