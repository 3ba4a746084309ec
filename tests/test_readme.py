"""The README tells the truth: its annotated request is what the service answers, its Results
table what the simulator reports, and its two commands are the Makefile's."""

from __future__ import annotations

import json
import re
from decimal import Decimal
from pathlib import Path

from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings
from service.simulation_cli import summary_rows
from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, compare

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
#: Values that differ between runs (wall time) or by rounding alone (a residual at 1e-18).
VARYING = {"solve_time_us"}
TINY = {"task_residual"}


def _section(title: str) -> str:
    start = README.index(f"## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start:end if end >= 0 else None]


def _close(shown, actual, path: str) -> None:
    """``shown`` (parsed with Decimal floats, so its digits are known) is ``actual`` rounded."""
    if isinstance(shown, dict):
        assert isinstance(actual, dict) and set(shown) == set(actual), (path, set(shown) ^ set(actual))
        for key in shown:
            if key in VARYING:
                continue
            if key in TINY:
                assert abs(actual[key]) < 1e-12, (path, key)
                continue
            _close(shown[key], actual[key], f"{path}.{key}")
    elif isinstance(shown, list):
        assert isinstance(actual, list) and len(shown) == len(actual), path
        for i, (a, b) in enumerate(zip(shown, actual)):
            _close(a, b, f"{path}[{i}]")
    elif isinstance(shown, Decimal):
        places = shown.as_tuple().exponent
        assert abs(float(shown) - actual) <= 0.5 * 10.0 ** places * (1 + 1e-9) + 1e-15, (path, shown, actual)
    else:
        assert shown == actual, (path, shown, actual)


def test_the_annotated_request_is_what_the_service_answers():
    section = _section("One request, annotated")
    body = json.loads(re.search(r"-d '(\{.*?\})'", section, re.S).group(1))
    shown = json.loads(re.search(r"```json\n(.*?)```", section, re.S).group(1), parse_float=Decimal)
    with TestClient(create_app(Settings())) as client:
        answer = client.post("/v1/resolve", json=body)
    assert answer.status_code == 200
    _close(shown, answer.json(), "answer")


def test_the_results_table_is_what_the_simulator_reports():
    section = _section("Results")
    assert "stribeck compare --markdown --quiet" in section
    rows = [[cell.strip() for cell in re.split(r"(?<!\\)\|", line.strip()[1:-1])]  # a Markdown "\|" is no separator
            for line in section.splitlines() if line.startswith("|") and not line.startswith("|---")]
    header, *table = rows
    assert header[1:] == ["pinv", "gpm", "qp"]
    model = FreeFloatingModel()
    results = compare(model, Scenario.for_robot(model.robot, {}), [make_resolver(name) for name in header[1:]])
    live = {row[0].replace("|", "\\|"): row[1:] for row in summary_rows(results)}
    assert table and all(row[1:] == live[row[0]] for row in table), [(row, live.get(row[0])) for row in table]


def test_the_first_screen_gives_the_two_commands_of_the_makefile():
    first_screen = README[:README.index("## Words used here")]
    assert "make serve" in first_screen and "make test" in first_screen
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    assert re.search(r"^serve:", makefile, re.M) and re.search(r"^test:", makefile, re.M)
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert "make test" in ci
    assert len(README.splitlines()) <= 220  # a user guide, not a report
