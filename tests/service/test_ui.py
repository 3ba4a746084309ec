"""/ui and its assets (served offline, shipped in the package) and /v1/compare?series=true, which the
page plots. The page itself is tested in a browser: tests/ui."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from service.routers.ui import ASSETS_DIRECTORY, ASSETS_URL
from tests.service.conftest import REPO

SHORT = {"duration": 4.0, "resolvers": [{"resolver": "pinv"}, {"resolver": "qp", "label": "slack qp"}]}
ASSET_FILES = sorted(p for p in Path(str(ASSETS_DIRECTORY)).rglob("*") if p.is_file())


def test_the_page_is_served_without_an_api_key_and_is_not_in_the_api_document():
    from tests.service.conftest import make_client

    with make_client(api_key="sekret") as client:
        page = client.get("/ui")
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        assert client.get("/ui?run=1&control_period=0.2").text == page.text  # state lives in the browser
        assert client.get("/v1/robots").status_code == 401  # the API itself still asks for the key
        assert "/ui" not in client.get("/openapi.json").json()["paths"]


def test_every_asset_the_page_references_is_served_by_the_app(client):
    html = client.get("/ui").text
    linked = re.findall(r'(?:href|src)="(ui/assets/[^"]+)"', html)
    assert {"ui/assets/app.js", "ui/assets/app.css", "ui/assets/vendor/uplot/uPlot.min.css"} <= set(linked)
    modules = ["ui/assets/app.js"]
    seen = set()
    while modules:  # follow the ES module imports
        path = modules.pop()
        if path in seen:
            continue
        seen.add(path)
        source = client.get("/" + path)
        assert source.status_code == 200, path
        assert source.headers["content-type"].startswith(("text/javascript", "application/javascript"))
        base = path.rsplit("/", 1)[0]
        for target in re.findall(r'^import .* from "\./([^"]+)";$', source.text, flags=re.M):
            modules.append(f"{base}/{target}")
    assert "ui/assets/vendor/uplot/uPlot.esm.js" in seen
    for path in linked:
        assert client.get("/" + path).status_code == 200, path


@pytest.mark.parametrize("path", ASSET_FILES, ids=lambda p: str(p.relative_to(Path(str(ASSETS_DIRECTORY)))))
def test_no_asset_loads_anything_from_another_host(path):
    if path.suffix not in (".html", ".js", ".css"):
        return
    text = path.read_text()
    code = re.sub(r"//[^\n]*|/\*.*?\*/|<!--.*?-->", "", text, flags=re.S)  # URLs in comments load nothing
    assert not re.search(r"""(?:src|href|url\(|import|from|fetch\()\s*=?\s*["']?(?:https?:)?//""", code), path


def test_the_package_data_ships_every_asset_and_the_charting_library_keeps_its_licence():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["service"]
    shipped = {path for pattern in patterns for path in (REPO / "service").glob(pattern)}  # setuptools' glob rules
    assert set(ASSET_FILES) <= shipped, sorted(set(ASSET_FILES) - shipped)
    licence = (Path(str(ASSETS_DIRECTORY)) / "vendor" / "uplot" / "LICENSE").read_text()
    assert "MIT License" in licence and "Leon Sorokin" in licence


def test_compare_with_series_adds_each_runs_series_and_keeps_the_summaries(client):
    plain = client.post("/v1/compare", json=SHORT)
    full = client.post("/v1/compare?series=true&max_points=11", json=SHORT)
    assert plain.status_code == full.status_code == 200, full.text
    plain, full = plain.json(), full.json()
    assert "series" not in plain["results"][0]
    for a, b in zip(plain["results"], full["results"]):
        assert (a["label"], a["resolver"]) == (b["label"], b["resolver"])
        timing = ("wall_time_s", "solve_time_us")
        assert {k: v for k, v in a["summary"].items() if k not in timing} == {k: v for k, v in b["summary"].items() if k not in timing}
        series = b["series"]
        assert len(series["t"]) == 11 and series["t"][0] == 0.0 and series["t"][-1] == pytest.approx(4.0)
        assert len(b["joint_names"]) == len(series["dq"][0]) == len(series["tau"][0])
        assert len(series["tracking_error_position"]) == 11


def test_the_same_run_gives_the_same_series_through_simulate_and_compare(client):
    compared = client.post("/v1/compare?series=true", json=SHORT).json()["results"][1]
    simulated = client.post("/v1/simulate", json={"duration": 4.0, "resolver": "qp"}).json()
    assert compared["series"]["dq"] == simulated["series"]["dq"]
    assert compared["joint_names"] == simulated["joint_names"]


def test_compare_series_are_bounded_over_all_runs():
    from tests.service.conftest import make_client

    with make_client(max_series_points=30) as client:
        body = {**SHORT, "resolvers": SHORT["resolvers"] * 2}
        assert client.post("/v1/compare?series=true&max_points=15", json=SHORT).status_code == 200
        refused = client.post("/v1/compare?series=true&max_points=15", json=body)
        assert refused.status_code == 422
        assert refused.json()["errors"][0]["field"] == "max_points"
        assert "each of the 4 runs" in refused.json()["detail"]
        assert client.post("/v1/compare", json=body).status_code == 200  # without series nothing is kept


def test_a_queued_compare_with_series_answers_the_synchronous_body(tmp_path):
    from tests.service.conftest import make_client
    from tests.service.test_queued_jobs import follow, without_timings

    with make_client(data_dir=str(tmp_path / "data")) as client:
        created = client.post("/v1/compare/jobs?series=true&max_points=11", json=SHORT)
        assert created.status_code == 202, created.text
        status = follow(client, created.headers["location"])
        assert status["state"] == "done", status
        synchronous = client.post("/v1/compare?series=true&max_points=11", json=SHORT).json()
        assert without_timings(status["result"]) == without_timings(synchronous)
        assert len(status["result"]["results"][1]["series"]["t"]) == 11
        refused = client.post("/v1/compare/jobs?series=true&max_points=100000", json={**SHORT, "duration": 2000.0})
        assert refused.status_code == 422 and refused.json()["errors"][0]["field"] == "max_points"
