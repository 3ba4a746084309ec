"""Jobs and sweeps belong to the API key that created them; what a sweep writes cannot attack the
spreadsheet that opens its CSV; links come from the configured public base URL, never the Host
header. One real server with two keys.

Before: key B could read and cancel key A's jobs given the id; labels such as
``=HYPERLINK("http://evil.example/?x="&A1,"x")`` came out verbatim in ``rows?format=csv``, and
labels with NUL or newlines were accepted; ``links.self`` echoed the Host header.
"""

from __future__ import annotations

import csv
import io
import sqlite3
import time
from types import SimpleNamespace

import httpx
import pytest

from tests.reliability.server import LocalServer

A = {"X-API-Key": "key-of-client-a-0123456789"}
B = {"Authorization": "Bearer key-of-client-b-9876543210"}
BASE = "https://stribeck.example"
#: Labels a spreadsheet would run as formulas, and one that only looks like a number.
FORMULAS = ['=HYPERLINK("http://evil.example/?x="&A1,"x")', "+cmd|' /C calc'!A0", "@SUM(A1:A9)", "-2+3"]
SPEC = {"variants": [{"resolver": "pinv", "label": FORMULAS[0]}, {"resolver": "gpm", "label": FORMULAS[1]},
                     {"resolver": "pinv", "label": FORMULAS[2]}, {"resolver": "gpm", "label": FORMULAS[3]}],
        "scenario": {"duration": 1.0}, "random": {"count": 1, "seed": 4, "goal_offset": 0.2}}


def _wait(client: httpx.Client, path: str, headers) -> dict:
    deadline = time.monotonic() + 120
    while (status := client.get(path, headers=headers).json())["state"] not in ("done", "failed", "cancelled"):
        assert time.monotonic() < deadline, status
        time.sleep(0.1)
    return status


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A server with two keys and a public base URL; a finished job and sweep of key A's."""
    data = tmp_path_factory.mktemp("ownership") / "data"
    env = {"STRIBECK_API_KEYS": f"{A['X-API-Key']},{B['Authorization'][7:]}", "STRIBECK_PUBLIC_BASE_URL": BASE,
           "STRIBECK_DATA_DIR": str(data)}
    with LocalServer(env) as server, httpx.Client(base_url=server.url, timeout=60) as client:
        job = client.post("/v1/simulate/jobs", json={"resolver": "pinv", "duration": 1.0}, headers=A)
        sweep = client.post("/v1/sweeps", json=SPEC, headers={**A, "Host": "evil.example"})
        assert job.status_code == sweep.status_code == 202, (job.text, sweep.text)
        yield SimpleNamespace(client=client, data=data, job=job.json(), sweep=sweep.json())


def test_links_come_from_the_public_base_url_not_the_host_header(served):
    job, sweep = served.job, served.sweep
    assert job["links"]["self"] == f"{BASE}/v1/jobs/{job['id']}"
    assert sweep["links"]["self"] == f"{BASE}/v1/sweeps/{sweep['id']}"  # created with Host: evil.example
    assert all(link.startswith(BASE) for name, link in sweep["links"].items() if name != "plots")


def test_another_key_finds_nothing_as_for_an_unknown_id(served):
    client, job, sweep = served.client, served.job, served.sweep
    paths = [f"/v1/jobs/{job['id']}", f"/v1/sweeps/{sweep['id']}", f"/v1/jobs/{sweep['id']}",
             f"/v1/sweeps/{sweep['id']}/rows", f"/v1/sweeps/{sweep['id']}/plots/velocity_jumps.png"]
    for path in paths:
        for method in ("GET",) if "/rows" in path or "/plots" in path else ("GET", "DELETE"):
            other = client.request(method, path, headers=B)
            unknown = client.request(method, path.replace(job["id"], "0" * 32).replace(sweep["id"], "0" * 32),
                                     headers=B)
            # The same answer as an id that does not exist: nothing says the job is there.
            assert other.status_code == unknown.status_code == 404, (method, path, other.text)
            assert other.json()["errors"][0]["type"] == unknown.json()["errors"][0]["type"]
            assert other.json()["detail"].replace(job["id"], "ID").replace(sweep["id"], "ID") == \
                unknown.json()["detail"].replace("0" * 32, "ID")
    # Key B's DELETEs changed nothing: both run to done for key A.
    assert _wait(client, f"/v1/jobs/{job['id']}", A)["state"] == "done"
    assert _wait(client, f"/v1/sweeps/{sweep['id']}", A)["state"] == "done"


def test_the_store_keeps_an_identity_of_the_key_never_the_key(served):
    _wait(served.client, f"/v1/jobs/{served.job['id']}", A)
    with sqlite3.connect(served.data / "jobs.sqlite") as db:
        owners = {row[0] for row in db.execute("SELECT owner_key FROM jobs")}
    assert len(owners) == 1 and None not in owners
    stored = b"".join(path.read_bytes() for path in served.data.glob("jobs.sqlite*"))
    key = A["X-API-Key"].encode()
    assert key not in stored and key.hex().encode() not in stored


def test_csv_cells_a_spreadsheet_would_run_are_text(served):
    client, sweep = served.client, served.sweep
    assert _wait(client, f"/v1/sweeps/{sweep['id']}", A)["state"] == "done"
    table = list(csv.DictReader(io.StringIO(client.get(f"/v1/sweeps/{sweep['id']}/rows?format=csv", headers=A).text)))
    assert [row["label"] for row in table] == ["'" + label for label in FORMULAS]  # shown as text, never run
    for row in table:
        for name, cell in row.items():
            assert not cell.startswith(("=", "+", "-", "@", "\t", "\r")), (name, cell)


def test_labels_with_control_characters_are_422_naming_the_field(served):
    client = served.client
    for label in ("a\u0000b", "two\nlines", "carriage\rreturn", "bidi\u202eoverride"):
        sweep = client.post("/v1/sweeps", json={**SPEC, "variants": [{"resolver": "pinv", "label": label}]}, headers=A)
        assert sweep.status_code == 422 and sweep.json()["errors"][0]["field"] == "variants[0].label", sweep.text
        compare = client.post("/v1/compare", json={"resolvers": [{"resolver": "pinv"}, {"resolver": "gpm", "label": label}]},
                              headers=A)
        assert compare.status_code == 422 and compare.json()["errors"][0]["field"] == "resolvers[1].label", compare.text
        assert "U+" in compare.json()["detail"]


def test_number_cells_stay_numbers_and_text_cells_are_neutralised():
    from service.sweeps import rows_csv

    row = {"run_index": 0, "scenario_index": 0, "label": "-1", "resolver": "pinv", "error": "\tx", "summary": None,
           "varied": {"clik_gain": -0.5, "note": "@home", "plain": "text"}, "scenario": {}}
    (cells,) = csv.DictReader(io.StringIO(rows_csv([row]).decode()))
    assert cells["varied.clik_gain"] == "-0.5"  # a number column: written as the number
    assert (cells["label"], cells["error"], cells["varied.note"], cells["varied.plain"]) == ("'-1", "'\tx", "'@home", "text")
