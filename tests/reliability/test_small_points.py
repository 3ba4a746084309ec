"""Smaller holes, each on a real server: a 503 of an unusable STRIBECK_DATA_DIR names no server
path; /readyz costs next to nothing however often it is called; a JSON body with a key twice is a
422 naming it.

Before: the 503 named the data directory and the OS error; /readyz ran every resolver and QP
backend on every call (about three resolves each, open to anyone); duplicate keys were accepted
(the last one won, silently).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.reliability.raw_http import KeepAliveClient
from tests.reliability.server import LocalServer
from tests.service.conftest import resolve_body


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    # A file where the data directory should be: nothing can be created under it.
    blocker = tmp_path_factory.mktemp("data") / "not-a-directory"
    blocker.write_text("")
    with LocalServer({"STRIBECK_DATA_DIR": str(blocker / "stribeck")}) as running:
        running.blocker = blocker
        yield running


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_an_unusable_data_dir_is_a_503_that_names_no_server_path(server):
    client = KeepAliveClient(server.port)
    try:
        status, headers, body = client.request("POST", "/v1/simulate/jobs", {"resolver": "pinv", "duration": 1.0})
        get_status, _, get_body = client.request("GET", "/v1/sweeps/" + "0" * 32)
    finally:
        client.close()
    assert status == 503 and headers["content-type"] == "application/problem+json" and "retry-after" in headers
    problem = json.loads(body)
    assert problem["errors"][0]["type"] == "store_unavailable" and "STRIBECK_DATA_DIR" in problem["detail"]
    for text in (body.decode(), get_body.decode()):
        assert str(server.blocker.parent) not in text and "/tmp" not in text and "Errno" not in text, text
    assert get_status in (404, 503)
    assert str(server.blocker) in server.log()  # the operator learns where, from the server's log


def test_readyz_costs_about_what_healthz_costs(server):
    client = KeepAliveClient(server.port)
    try:
        def cpu_of(path: str, calls: int = 400) -> float:
            before = _cpu_seconds(server.pid)
            for _ in range(calls):
                status, _, body = client.request("GET", path)
                assert status == 200, body
            return _cpu_seconds(server.pid) - before

        healthz, readyz = cpu_of("/healthz"), cpu_of("/readyz")
        assert json.loads(client.request("GET", "/readyz")[2])["status"] == "ready"
    finally:
        client.close()
    # Each check is about three resolves (~1-2 ms here); 400 of them would be 0.4 s or more.
    assert readyz < healthz + 0.15, (healthz, readyz)


@pytest.mark.parametrize("body,field", [
    ('{"resolver": "pinv", "resolver": "gpm", STATE}', "resolver"),
    ('{"resolver": "qp", "qp": {"margin": 0.05, "margin": 0.5}, STATE}', "qp.margin"),
    ('{"requests": [{"resolver": "pinv", STATE}, {"resolver": "pinv", STATE, "twist": [0, 0, 0, 0, 0, 0]}]}',
     "requests[1].twist"),
])
def test_a_key_twice_in_a_body_is_a_422_naming_it(server, body, field):
    state = json.dumps({k: v for k, v in resolve_body().items() if k in ("q", "dq", "twist")})[1:-1]
    raw = body.replace("STATE", state)
    path = "/v1/resolve/batch" if field.startswith("requests") else "/v1/resolve"
    client = KeepAliveClient(server.port)
    try:
        client.sock.sendall((f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
                             f"Content-Length: {len(raw)}\r\n\r\n{raw}").encode())
        status, headers, answer = client.response()
    finally:
        client.close()
    problem = json.loads(answer)
    assert status == 422 and headers["content-type"] == "application/problem+json", answer
    assert problem["errors"][0]["field"] == field and problem["errors"][0]["type"] == "duplicate_key"
    assert field in problem["detail"]
