"""Graceful shutdown: SIGTERM while work is in flight finishes or cancels it cleanly, and nothing
half-written is left behind (HTTP bodies or the CLI's output files).

tests/service/test_cli.py checks a JSON simulation cancelled by SIGTERM (503). Here: CSV bodies
(a streamed-looking format that must still be all or nothing), a burst of resolves in flight at
SIGTERM (each answered completely or refused before any byte), and the ``stribeck simulate``
command's --json/--csv/--plot files when SIGTERM lands anywhere in the run.
"""

import asyncio
import concurrent.futures
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from bench.load_test import Connection, encode_post
from tests.reliability.server import LocalServer
from tests.service.conftest import resolve_body

STRIBECK = Path(sys.executable).with_name("stribeck")
PNG_END = b"IEND\xaeB`\x82"


def _wait_for_job(server: LocalServer, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if "stribeck_jobs_running 1.0" in httpx.get(server.url + "/metrics", timeout=5).text:
            return
        time.sleep(0.05)
    raise AssertionError("the simulation never started")


def _complete_csv(text: str) -> bool:
    lines = text.splitlines()
    width = len(lines[0].split(","))
    return text.endswith("\n") and len(lines) > 1 and all(len(line.split(",")) == width for line in lines)


def test_sigterm_during_a_csv_simulation_gives_a_whole_answer_or_a_clean_503():
    server = LocalServer().start()
    try:
        body = {"resolver": "gpm", "duration": 1000.0}  # ~10 s of work: still running at SIGTERM
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            pending = pool.submit(httpx.post, server.url + "/v1/simulate?format=csv&max_points=100000",
                                  json=body, timeout=60)
            _wait_for_job(server)
            server.terminate()
            response = pending.result()
        assert server.wait(30) in (0, -signal.SIGTERM)
    finally:
        server.stop()
    if response.status_code == 200:
        assert response.headers["content-type"].startswith("text/csv") and _complete_csv(response.text)
    else:
        assert response.status_code == 503, response.text
        assert response.headers["content-type"] == "application/problem+json"
        assert response.json()["errors"][0]["type"] == "shutting_down"
        assert "retry-after" in response.headers
    assert "Traceback" not in server.log()


async def _burst(host: str, port: int, raw: bytes, connections: int, stop_after: float, on_started) -> list[str]:
    """Keep ``connections`` keep-alive connections busy; classify every request's fate."""
    outcomes: list[str] = []
    started = asyncio.get_running_loop().time()

    async def one():
        connection = Connection(host, port)
        try:
            while asyncio.get_running_loop().time() - started < stop_after:
                try:
                    status, _, body = await connection.request(raw)
                except ConnectionRefusedError:
                    outcomes.append("refused")
                    return
                except asyncio.IncompleteReadError as exc:
                    outcomes.append("closed before answering" if not exc.partial else "PARTIAL ANSWER")
                    return
                except (ConnectionResetError, BrokenPipeError):
                    outcomes.append("closed before answering")
                    return
                outcomes.append("answered" if status == 200 and json.loads(body)["status"] == "ok" else f"HTTP {status}")
        finally:
            await connection.close()

    tasks = [asyncio.create_task(one()) for _ in range(connections)]
    await asyncio.sleep(0.5)
    on_started()
    await asyncio.gather(*tasks)
    return outcomes


def test_sigterm_under_resolve_load_answers_every_request_it_accepted():
    server = LocalServer().start()
    try:
        url = httpx.URL(server.url)
        raw = encode_post(url.host, url.port, "/v1/resolve", resolve_body("gpm"))
        outcomes = asyncio.run(_burst(url.host, url.port, raw, 16, 20.0, server.terminate))
        assert server.wait(30) in (0, -signal.SIGTERM)
    finally:
        server.stop()
    # Work was in flight when the signal came (a loaded machine still answers dozens in 0.5 s).
    assert outcomes.count("answered") > 20, outcomes[-20:]
    # Every request either got its whole, correct answer or was never taken (no byte sent back).
    assert set(outcomes) <= {"answered", "refused", "closed before answering"}, sorted(set(outcomes))
    assert "Traceback" not in server.log()


def _file_state(path: Path) -> str:
    """'absent', 'complete' or what is wrong with an output file of ``stribeck simulate``."""
    if not path.exists():
        return "absent"
    data = path.read_bytes()
    try:
        if path.suffix == ".json":
            json.loads(data)
        elif path.suffix == ".csv":
            if not _complete_csv(data.decode()):
                return "truncated csv"
        elif path.suffix == ".png" and not data.endswith(PNG_END):
            return "truncated png"
    except ValueError as exc:
        return f"broken {path.suffix}: {exc}"
    return "complete"


@pytest.fixture(scope="module")
def cli_run_seconds(tmp_path_factory):
    """Wall time of one uninterrupted CLI run writing all three outputs (the SIGTERM times span it)."""
    out = tmp_path_factory.mktemp("full")
    start = time.monotonic()
    subprocess.run(_cli_command(out), check=True, capture_output=True, timeout=300)
    elapsed = time.monotonic() - start
    assert {_file_state(out / f"out{s}") for s in (".json", ".csv", ".png")} == {"complete"}
    return elapsed


def _cli_command(out: Path) -> list[str]:
    return [str(STRIBECK), "simulate", "--resolver", "pinv", "--duration", "200", "--quiet",
            "--json", str(out / "out.json"), "--csv", str(out / "out.csv"), "--plot", str(out / "out.png")]


@pytest.mark.parametrize("fraction", [0.55, 0.7, 0.8, 0.88, 0.94, 0.98])
def test_sigterm_during_the_cli_leaves_no_half_written_file(tmp_path, cli_run_seconds, fraction):
    # The outputs are written in the last part of the run; these fractions land before, during and
    # between the three writes (the exact split varies with machine load). matplotlib writes a PNG
    # progressively, so a file written in place could be left truncated: every file is written
    # beside its name and renamed when complete, and SIGTERM interrupts like Ctrl-C.
    process = subprocess.Popen(_cli_command(tmp_path), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(fraction * cli_run_seconds)
    process.send_signal(signal.SIGTERM)
    code = process.wait(60)
    states = {s: _file_state(tmp_path / f"out{s}") for s in (".json", ".csv", ".png")}
    assert set(states.values()) <= {"absent", "complete"}, states
    # 0: finished first; 1: interrupted (the CLI's documented status) after cleanup; -15: the
    # signal landed outside the command (interpreter start-up and imports, or exit)
    assert code in (0, 1, -signal.SIGTERM), (code, process.stderr.read())
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"out{s}" for s, v in states.items() if v == "complete")
