"""The /ui dashboard in a real browser (chromium via Playwright) against a live server on 127.0.0.1.

The page is judged by what the API says: its metrics table must hold exactly the numbers of the
/v1/compare answer it received, and the same numbers (timings aside) as an independent /v1/compare
call with the same body; a link must reproduce the request; a bad field must be named.
"""

from __future__ import annotations

import json
import re
from urllib.parse import parse_qs, urlencode, urlsplit

import httpx

#: Metrics that measure the machine, not the run: they differ between two identical runs.
TIMINGS = ("wall_time_s", "solve_time_us")
#: pinv and qp: per variant a velocity and a torque chart, plus the two tracking-error charts.
DEFAULT_CHARTS = ["velocity-0", "torque-0", "velocity-1", "torque-1", "tracking-position", "tracking-orientation"]


def flatten(summary: dict, joint_names: list[str]) -> dict[str, object]:
    """The API's summary keyed as the table names its rows (``peak_dq[joint3]``, ``statuses.ok``)."""
    out = {}
    for metric, value in summary.items():
        if isinstance(value, list):
            out.update({f"{metric}[{joint_names[i]}]": v for i, v in enumerate(value)})
        elif isinstance(value, dict):
            out.update({f"{metric}.{part}": v for part, v in value.items()})
        else:
            out[metric] = value
    return out


def table_cells(page) -> dict[str, dict[str, object]]:
    """{label: {row key: exact value}} as the page's table holds them."""
    cells = page.eval_on_selector_all(
        "#metrics tbody td, #joint-metrics tbody td",
        "tds => tds.map(td => [td.dataset.label, td.dataset.key, td.dataset.value])",
    )
    table: dict[str, dict[str, object]] = {}
    for label, key, value in cells:
        assert value is not None, f"empty cell {key} of {label}"
        assert key not in table.get(label, {}), f"{key} of {label} shown twice"
        table.setdefault(label, {})[key] = json.loads(value)
    return table


JOB_STATUS = re.compile(r"^/v1/jobs/[^/]+$")


def run_and_capture(page, url: str):
    """Open ``url`` (which runs a compare), wait until the page is done; the compare's body and answer.

    The page queues the compare (POST /v1/compare/jobs?series=true) and polls its job: the answer
    is the ``result`` of the last status it read, as the network carried it."""
    statuses = []
    page.on("response", lambda r: JOB_STATUS.match(urlsplit(r.url).path) and statuses.append(r))
    with page.expect_request(lambda r: urlsplit(r.url).path == "/v1/compare/jobs" and r.method == "POST") as sent:
        page.goto(url)
    page.wait_for_selector("body[data-state=done]")
    assert "series=true" in urlsplit(sent.value.url).query
    final = statuses[-1].json()
    assert final["state"] == "done" and final["progress"] == 1.0, final
    return sent.value.post_data_json, final["result"]


def test_default_compare_shows_the_api_numbers_and_draws_the_charts(page, ui_server, artifacts):
    body, answer = run_and_capture(page, ui_server.url + "/ui?run=1")

    # /ui?run=1 is the default pinv vs qp compare on the paper's scenario.
    assert [entry["resolver"] for entry in body["resolvers"]] == ["pinv", "qp"]
    assert set(body) == {"robot", "resolvers"}, body
    assert [r["label"] for r in answer["results"]] == ["pinv", "qp"]

    charts = page.eval_on_selector_all(".chart", "figures => figures.map(f => f.dataset.chart)")
    assert charts == DEFAULT_CHARTS
    assert page.locator(".chart canvas").count() == len(DEFAULT_CHARTS)

    # The table is the answer the page received, every number exactly.
    joint_names = answer["results"][0]["joint_names"]
    table = table_cells(page)
    assert list(table) == ["pinv", "qp"]
    for result in answer["results"]:
        assert table[result["label"]] == flatten(result["summary"], joint_names)

    # ... and the API gives the same numbers to anyone who asks with the same body (the run is
    # deterministic; only the timings differ).
    direct = httpx.post(ui_server.url + "/v1/compare", json=body, timeout=300).json()
    for result, mine in zip(direct["results"], answer["results"]):
        expected = {k: v for k, v in result["summary"].items() if k not in TIMINGS}
        shown = {k: v for k, v in mine["summary"].items() if k not in TIMINGS}
        assert shown == expected

    # The velocity charts keep the band in view: the y range spans at least +-v_s.
    v_s = answer["scenario"]["stribeck_velocity"]
    spans = page.evaluate(
        "() => stribeckDashboard.plots().filter(p => p.id.startsWith('velocity')).map(p => [p.plot.scales.y.min, p.plot.scales.y.max])"
    )
    assert len(spans) == 2 and all(low <= -v_s and high >= v_s for low, high in spans), spans
    # Every sample of the answer is plotted.
    lengths = page.evaluate("() => stribeckDashboard.plots().map(p => p.plot.data[0].length)")
    assert set(lengths) == {len(answer["results"][0]["series"]["t"])}

    page.screenshot(path=str(artifacts / "dashboard-compare.png"), full_page=True)
    assert page.console_errors == []
    assert page.offsite == []


def test_the_joint_selector_plots_one_joint_with_its_command(page, ui_server):
    run_and_capture(page, ui_server.url + "/ui?run=1&duration=10")
    page.select_option("#joint", "2")
    labels = page.evaluate(
        "() => stribeckDashboard.plots().filter(p => p.id === 'velocity-0')[0].plot.series.slice(1).map(s => s.label)"
    )
    answer = page.evaluate("() => stribeckDashboard.lastResponse()")
    name = answer["results"][0]["joint_names"][2]
    assert labels == [f"dq {name}", f"dq_cmd {name}"]
    plotted = page.evaluate("() => stribeckDashboard.plots().filter(p => p.id === 'velocity-0')[0].plot.data[1]")
    assert plotted == [row[2] for row in answer["results"][0]["series"]["dq"]]
    assert page.console_errors == []


def test_the_url_holds_the_state_and_a_link_reproduces_the_compare(page, ui_server):
    page.goto(ui_server.url + "/ui")
    page.wait_for_selector("body[data-state=idle]")
    page.fill("#duration", "10")
    page.fill("#control_period", "0.2")
    page.fill("#stribeck_velocity", "0.005")
    page.select_option("#friction_mode", "paper")
    page.select_option("#plant", "kinematic")
    first, second = page.locator(".variant").nth(0), page.locator(".variant").nth(1)
    first.locator(".resolver").select_option("gpm")
    first.locator(".label").fill("gpm-sun")
    first.locator(".params").fill('{"factor": "sun"}')
    second.locator(".params").fill('{"margin": 0.05}')
    page.click("#add-variant")
    page.locator(".variant").nth(2).locator(".resolver").select_option("pinv")

    with page.expect_request(lambda r: urlsplit(r.url).path == "/v1/compare/jobs") as sent:
        page.click("#run")
    page.wait_for_selector("body[data-state=done]")
    body = sent.value.post_data_json
    assert body == {
        "robot": "paper_arm", "duration": 10, "control_period": 0.2, "stribeck_velocity": 0.005,
        "friction": {"mode": "paper"}, "plant": "kinematic",
        "resolvers": [
            {"resolver": "gpm", "label": "gpm-sun", "gpm": {"factor": "sun"}},
            {"resolver": "qp", "qp": {"margin": 0.05}},
            {"resolver": "pinv"},
        ],
    }
    link = page.url
    query = parse_qs(urlsplit(link).query)
    assert query["control_period"] == ["0.2"] and query["friction.mode"] == ["paper"]
    assert [json.loads(v) for v in query["v"]] == body["resolvers"]

    # The link, opened afresh with run=1, sends the same request and fills the same form.
    fresh = page.context.new_page()
    fresh.set_default_timeout(120_000)
    with fresh.expect_request(lambda r: urlsplit(r.url).path == "/v1/compare/jobs") as again:
        fresh.goto(link + "&run=1")
    fresh.wait_for_selector("body[data-state=done]")
    assert again.value.post_data_json == body
    assert fresh.input_value("#control_period") == "0.2"
    assert fresh.input_value("#friction_mode") == "paper"
    assert fresh.locator(".variant").nth(0).locator(".label").input_value() == "gpm-sun"
    assert fresh.locator("#metrics thead th").all_inner_texts()[1:] == ["gpm-sun (gpm)", "qp (qp)", "pinv (pinv)"]
    assert page.console_errors == []


def test_an_api_error_is_shown_naming_the_field(page, ui_server):
    # v_s must be > 0 and a qp margin >= 0: the API answers 422 naming both fields.
    query = urlencode([("stribeck_velocity", "-1"), ("v", json.dumps({"resolver": "pinv"})),
                       ("v", json.dumps({"resolver": "qp", "qp": {"margin": -1}})), ("run", "1")])
    with page.expect_response(lambda r: urlsplit(r.url).path == "/v1/compare/jobs") as info:
        page.goto(ui_server.url + "/ui?" + query)
    page.wait_for_selector("body[data-state=error]")
    problem = info.value.json()
    assert info.value.status == 422
    fields = {e["field"] for e in problem["errors"]}
    assert fields == {"stribeck_velocity", "resolvers[1].qp.margin"}, problem

    messages = page.locator("#messages p").all_inner_texts()
    assert len(messages) == 2
    for error in problem["errors"]:
        assert f"{error['field']}: {error['message']}" in messages
    # The inputs at fault are marked; the rest are not.
    assert "invalid" in page.get_attribute("#stribeck_velocity", "class")
    assert "invalid" in page.locator(".variant").nth(1).locator(".params").get_attribute("class")
    assert page.locator(".invalid").count() == 2
    assert page.locator("#results").is_hidden()
    # The browser reports the 422 itself as a failed resource; nothing else may be logged.
    assert all("422" in text for text in page.console_errors), page.console_errors


def test_a_parameter_block_that_is_not_json_is_named_before_sending(page, ui_server):
    page.goto(ui_server.url + "/ui")
    page.wait_for_selector("body[data-state=idle]")
    page.locator(".variant").nth(1).locator(".params").fill("{margin: 0.1")
    sent = []
    page.on("request", lambda r: urlsplit(r.url).path.startswith("/v1/compare") and sent.append(r))
    page.click("#run")
    page.wait_for_selector("body[data-state=error]")
    assert page.locator("#messages p").all_inner_texts()[0].startswith("resolvers[1].qp: parameters are not a JSON object")
    assert sent == []
    assert page.console_errors == []


def test_a_sweep_shows_its_progress_and_the_apis_statistics(page, ui_server):
    query = urlencode([("duration", "4"), ("mode", "sweep"), ("random.count", "2"), ("random.seed", "3"),
                       ("v", json.dumps({"resolver": "pinv"})), ("v", json.dumps({"resolver": "qp"})), ("run", "1")])
    statuses = []
    status_path = re.compile(r"^/v1/sweeps(/[^/]+)?$")  # the POST and each poll; not rows or plots
    page.on("response", lambda r: status_path.match(urlsplit(r.url).path) and statuses.append(r))
    with page.expect_request(lambda r: urlsplit(r.url).path == "/v1/sweeps" and r.method == "POST") as sent:
        page.goto(ui_server.url + "/ui?" + query)
    page.wait_for_selector("body[data-state=done]")
    assert sent.value.post_data_json == {
        "variants": [{"resolver": "pinv"}, {"resolver": "qp"}],
        "scenario": {"robot": "paper_arm", "duration": 4},
        "random": {"count": 2, "seed": 3},
        "engine": "local",
    }
    final = statuses[-1].json()
    assert final["state"] == "done" and final["runs_done"] == final["runs_total"] == 4
    # The table is the API's statistics, every number exactly; and the API says the same when asked again.
    cells = page.eval_on_selector_all(
        "#statistics tbody tr", "rows => rows.map(r => [...r.cells].map(td => JSON.parse(td.dataset.value)))"
    )
    fields = ["metric", "a", "b", "n", "mean_difference", "median_difference", "ci95", "win_rate", "wins", "ties"]
    assert cells == [[entry[f] for f in fields] for entry in final["statistics"]]
    assert httpx.get(ui_server.url + final["links"]["self"]).json()["statistics"] == final["statistics"]
    assert {entry["n"] for entry in final["statistics"]} == {2}
    # The ECDF figure of the first metric is shown (a PNG the server drew).
    page.wait_for_function("() => document.querySelector('#sweep-plot').naturalWidth > 0")
    assert page.locator("#results").is_hidden()
    assert page.console_errors == []
    assert page.offsite == []


def test_a_bad_sweep_field_is_named(page, ui_server):
    query = urlencode([("duration", "4"), ("mode", "sweep"), ("random.count", "0"), ("run", "1")])
    with page.expect_response(lambda r: urlsplit(r.url).path == "/v1/sweeps") as info:
        page.goto(ui_server.url + "/ui?" + query)
    page.wait_for_selector("body[data-state=error]")
    assert info.value.status == 422
    assert [e["field"] for e in info.value.json()["errors"]] == ["random.count"]
    assert page.locator("#messages p").all_inner_texts()[0].startswith("random.count: ")
    assert "invalid" in page.get_attribute("#random_count", "class")


def test_with_an_api_key_the_page_asks_for_it_and_then_works(browser, tmp_path):
    from tests.reliability.server import LocalServer

    with LocalServer({"STRIBECK_API_KEY": "ground-station-key", "STRIBECK_DATA_DIR": str(tmp_path)}) as server:
        context = browser.new_context()
        try:
            page = context.new_page()
            page.set_default_timeout(120_000)
            page.goto(server.url + "/ui")
            page.wait_for_selector("body[data-state=error]")
            assert any("API key" in text for text in page.locator("#messages p").all_inner_texts())
            page.fill("#api_key", "ground-station-key")
            page.dispatch_event("#api_key", "change")
            with page.expect_request(lambda r: urlsplit(r.url).path == "/v1/robots") as sent:
                page.reload()
            page.wait_for_selector("body[data-state=idle]")
            assert sent.value.headers["x-api-key"] == "ground-station-key"
            assert page.locator("#robot option").count() >= 1
            assert "ground-station-key" not in page.url  # the key is never part of the link
        finally:
            context.close()


def test_a_plan_variant_runs_beside_the_others_with_the_api_numbers(page, ui_server, artifacts):
    # the paper's manoeuvre at 5 Hz: the plan variant plans first (seconds), then follows its plan
    page.goto(ui_server.url + "/ui?control_period=0.2")
    page.wait_for_selector("body[data-state=idle]")
    page.click("#add-plan")
    row = page.locator(".variant").nth(2)
    assert row.locator(".label").input_value() == "plan"
    assert json.loads(row.locator(".params").input_value()) == {"sign_policy": "plan"}
    with page.expect_request(lambda r: urlsplit(r.url).path == "/v1/compare/jobs") as sent:
        page.click("#run")
    page.wait_for_selector("body[data-state=done]", timeout=240_000)
    assert sent.value.post_data_json["resolvers"][2] == {"resolver": "qp", "label": "plan", "qp": {"sign_policy": "plan"}}
    answer = page.evaluate("() => stribeckDashboard.lastResponse()")
    assert [r["label"] for r in answer["results"]] == ["pinv", "qp", "plan"]
    table = table_cells(page)
    joint_names = answer["results"][0]["joint_names"]
    assert table["plan"] == flatten(answer["results"][2]["summary"], joint_names)
    charts = page.eval_on_selector_all(".chart", "figures => figures.map(f => f.dataset.chart)")
    assert {"velocity-2", "torque-2"} <= set(charts)
    page.screenshot(path=str(artifacts / "dashboard-plan.png"), full_page=True)
    assert page.console_errors == [] and page.offsite == []
