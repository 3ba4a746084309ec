from schemas.health import Health, Readiness
from tests.service.conftest import resolve_body


def test_healthz_imports_the_compiled_modules(client):
    response = client.get("/healthz")
    assert response.status_code == 200
    health = Health.model_validate(response.json())
    assert set(health.modules) == {"solvers._native", "solvers._kinematics", "pinocchio", "proxsuite", "osqp", "daqp"}
    assert all(version != "unknown" for version in health.modules.values())


def test_readyz_solves_a_tiny_problem_with_every_resolver(client):
    response = client.get("/readyz")
    assert response.status_code == 200, response.text
    ready = Readiness.model_validate(response.json())
    assert ready.status == "ready" and "paper_arm" in ready.robots
    from solvers.resolvers.qp import BACKEND_NAMES, BACKENDS

    assert set(BACKENDS) == set(BACKEND_NAMES)  # every backend installed here
    assert ready.resolvers == {"pinv": "ok", "gpm": "ok", **{f"qp/{b}": "ok" for b in BACKEND_NAMES}}


def test_readyz_is_503_when_a_backend_cannot_answer(client, monkeypatch):
    from service import readiness
    from service.routers import health

    class Broken:
        name = "qp"

        def resolve(self, task):
            raise ValueError("backend crashed")

    monkeypatch.setitem(readiness._RESOLVERS, "qp/osqp", Broken())
    monkeypatch.setattr(health, "_READINESS", readiness.CachedReadiness())  # not an answer of an earlier test
    response = client.get("/readyz")
    assert response.status_code == 503
    assert response.json()["status"] == "not ready"
    assert response.json()["resolvers"]["qp/osqp"].startswith("failed")


def _sample(text: str, name: str, **labels) -> float:
    """Sum of the samples of ``name`` whose labels include ``labels``."""
    return sum(
        float(line.rsplit(" ", 1)[1])
        for line in text.splitlines()
        if line.startswith(name + "{") and all(f'{k}="{v}"' in line for k, v in labels.items())
    )


def test_metrics_count_requests_by_endpoint_status_and_resolver(client):
    before = client.get("/metrics").text
    client.post("/v1/resolve", json=resolve_body("gpm"))
    client.post("/v1/resolve", json=resolve_body("gpm", q=[0.0]))  # 422
    response = client.get("/metrics")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/plain")
    after = response.text
    for status in ("200", "422"):
        labels = {"endpoint": "/v1/resolve", "method": "POST", "status": status}
        assert _sample(after, "stribeck_http_requests_total", **labels) == _sample(before, "stribeck_http_requests_total", **labels) + 1
    assert _sample(after, "stribeck_resolver_solve_seconds_count", resolver="gpm") == _sample(
        before, "stribeck_resolver_solve_seconds_count", resolver="gpm") + 1
    assert "stribeck_http_request_duration_seconds_bucket" in after
    assert "stribeck_resolver_fallbacks_total" in after or "stribeck_resolver_fallbacks" in after


def test_unknown_paths_share_one_metrics_label(client):
    client.get("/no/such/path/123")
    client.get("/no/such/path/456")
    text = client.get("/metrics").text
    assert "/no/such/path" not in text
    assert _sample(text, "stribeck_http_requests_total", endpoint="unmatched", status="404") >= 2


def test_startup_shortens_the_gil_switch_interval(client):
    import sys

    # Job threads must not hold the GIL for Python's default 5 ms while resolves wait.
    assert sys.getswitchinterval() == client.app.state.settings.switch_interval_seconds == 5e-4
