"""Without the optional extras (matplotlib: ``stribeck[plots]``, pyarrow: ``stribeck[parquet]``) the
service starts, serves its OpenAPI document and dashboard and answers everything but those two
formats, which answer 501 with a problem naming the extra; the CLI says so in one line, before any
run. With them, the CSV (written without pyarrow) and the Parquet table hold the same values."""

import csv
import io
import json
import subprocess
import sys

import pyarrow.parquet as pq
import pytest

from service.cli import main
from service.simulation_cli import main as simulation_main
from service.sweeps import rows_csv, rows_parquet
from tests.service.conftest import REPO, make_client, resolve_body
from tests.service.test_simulation_cli import SHORT
from tests.service.test_sweep_cli import direct_rows, small_spec, write_spec
from tests.service.test_sweeps import sweeps_client, wait_for

LIBRARIES = ("matplotlib", "pyarrow")
PROBLEM = "application/problem+json"
SHORT_RUN = {"resolver": "pinv", "duration": 1.0, "control_period": 0.1}


@pytest.fixture
def without_extras(monkeypatch):
    """matplotlib and pyarrow as if not installed: ``import`` raises ImportError, find_spec says None."""
    for name in LIBRARIES:
        monkeypatch.setitem(sys.modules, name, None)


def assert_missing_extra(response, extra: str, field: str) -> None:
    assert response.status_code == 501, response.text
    assert response.headers["content-type"].startswith(PROBLEM)
    problem = response.json()
    assert f"pip install 'stribeck[{extra}]'" in problem["detail"], problem
    assert problem["errors"] == [{"field": field, "message": problem["errors"][0]["message"],
                                  "type": "extra_not_installed"}], problem


FRESH_PROCESS = """
import sys
for name in LIBRARIES:
    sys.modules[name] = None  # as if not installed
from fastapi.testclient import TestClient
from service.app import create_app
from service.settings import Settings

with TestClient(create_app(Settings()), raise_server_exceptions=False) as client:
    openapi = client.get("/openapi.json")
    assert openapi.status_code == 200, openapi.text
    paths = openapi.json()["paths"]
    for path, method in (("/v1/simulate", "post"), ("/v1/compare", "post"), ("/v1/sweeps/{sweep_id}/rows", "get"),
                         ("/v1/sweeps/{sweep_id}/plots/{metric}.png", "get")):
        assert "501" in paths[path][method]["responses"], path
    for page in ("/ui", "/docs", "/redoc"):
        assert client.get(page).status_code == 200, page
    answer = client.post("/v1/resolve", json=RESOLVE)
    assert answer.status_code == 200 and answer.json()["status"] in ("ok", "degraded"), answer.text
    figure = client.post("/v1/simulate?format=png", json=SHORT_RUN)
    assert figure.status_code == 501, figure.text
loaded = [name for name in LIBRARIES if sys.modules.get(name) is not None]
assert not loaded, loaded
print("ok")
"""


def test_a_fresh_service_without_the_extras_serves_its_documents_dashboard_and_resolves():
    script = (FRESH_PROCESS.replace("LIBRARIES", repr(LIBRARIES)).replace("RESOLVE", repr(resolve_body("qp")))
              .replace("SHORT_RUN", repr(SHORT_RUN)))
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stdout + done.stderr


def test_png_answers_501_naming_the_plots_extra_before_running(without_extras):
    with make_client() as client:
        assert_missing_extra(client.post("/v1/simulate", params={"format": "png"}, json=SHORT_RUN), "plots", "format")
        assert_missing_extra(client.post("/v1/simulate", headers={"Accept": "image/png"}, json=SHORT_RUN),
                             "plots", "format")
        compare = {"duration": 1.0, "control_period": 0.1, "resolvers": [{"resolver": "pinv"}, {"resolver": "gpm"}]}
        assert_missing_extra(client.post("/v1/compare", params={"format": "png"}, json=compare), "plots", "format")
        # The other formats need no extra.
        assert client.post("/v1/simulate", json=SHORT_RUN).status_code == 200
        series = client.post("/v1/simulate", params={"format": "csv"}, json=SHORT_RUN)
        assert series.status_code == 200 and series.text.startswith("t_s,")
        assert client.post("/v1/compare", json=compare).status_code == 200


def test_sweep_rows_as_csv_need_no_extra_parquet_and_plots_answer_501(tmp_path, without_extras):
    with sweeps_client(tmp_path) as client:
        created = client.post("/v1/sweeps", json={"variants": [{"resolver": "pinv"}, {"resolver": "gpm"}],
                                                  "scenario": {"duration": 1.0, "control_period": 0.1},
                                                  "random": {"count": 1, "seed": 2}})
        assert created.status_code == 202, created.text
        location = created.headers["location"]
        assert wait_for(client, location)["state"] == "done"
        table = list(csv.DictReader(io.StringIO(client.get(f"{location}/rows", params={"format": "csv"}).text)))
        assert [row["label"] for row in table] == ["pinv", "gpm"]
        assert_missing_extra(client.get(f"{location}/rows", params={"format": "parquet"}), "parquet", "format")
        assert_missing_extra(client.get(f"{location}/plots/velocity_jumps.png"), "plots", "")
        # An unknown sweep is still a 404, whatever is installed.
        assert client.get("/v1/sweeps/0123abcd/rows", params={"format": "parquet"}).status_code == 404


def test_the_csv_table_holds_the_parquet_table_values(tmp_path):
    rows = direct_rows(small_spec(count=1))
    rows[0]["error"] = 'a "quoted", multi-line\nerror'  # text that CSV must quote
    parquet = pq.read_table(io.BytesIO(rows_parquet(rows))).to_pylist()
    table = list(csv.DictReader(io.StringIO(rows_csv(rows).decode(), newline="")))
    assert len(table) == len(parquet) == len(rows) and list(table[0]) == list(parquet[0])
    for text_row, typed_row in zip(table, parquet):
        for name, value in typed_row.items():
            cell = text_row[name]
            if value is None:
                assert cell == "", name
            elif isinstance(value, str):
                assert cell == value, name
            else:
                assert type(value)(cell) == value, name  # numbers round-trip exactly
    assert json.loads(table[1]["scenario"]) == rows[1]["scenario"]


def test_cli_plot_without_the_plots_extra_is_one_line_before_the_run(tmp_path, capsys, without_extras):
    png = tmp_path / "run.png"
    assert simulation_main(["simulate", *SHORT, "--plot", str(png)]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [
        "invalid input: --plot: PNG figures need matplotlib, which is not installed: pip install 'stribeck[plots]'"]
    assert captured.out == "" and not png.exists()  # refused before the run: no table printed
    # The other outputs need no extra.
    assert simulation_main(["simulate", *SHORT, "--json", str(tmp_path / "run.json")]) == 0
    assert json.loads((tmp_path / "run.json").read_text())["scenario"]["duration"] == 4.0


def test_cli_sweep_without_the_extras_says_which_in_one_line_or_skips_them(tmp_path, capsys, without_extras):
    spec = write_spec(tmp_path, small_spec(count=1, duration=1.0))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "invalid input: PNG figures need matplotlib, which is not installed: pip install 'stribeck[plots]' (or --no-plots)"]
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "invalid input: Parquet tables need pyarrow, which is not installed: pip install 'stribeck[parquet]' "
        "(or --no-parquet)"]
    assert not out.exists()  # nothing ran
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet", "--no-plots", "--no-parquet"]) == 0
    assert sorted(path.name for path in out.iterdir() if not path.name.startswith(".")) == [
        "rows.csv", "statistics.json", "sweep.sqlite"]
