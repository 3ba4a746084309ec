"""/v1/resolve/batch builds one resolver, limits and step settings per distinct setup in a batch,
and still answers every entry exactly as /v1/resolve answers it alone."""

import math

import pytest

from schemas.resolve import BatchRequest
from service.routers import resolve as resolve_router
from tests.service.conftest import make_client, resolve_body

STATES = [
    {"twist": [0.01, -0.005, 0.002, 0.001, 0.0, -0.002]},
    {"twist": [-0.02, 0.004, 0.0, 0.0, 0.003, 0.001], "dq": [0.004, 0.0, -0.001, 0.002, 0.0, 0.001, -0.003]},
    {"twist": [0.0, 0.0, 0.015, -0.002, 0.0, 0.0], "window_weight": 0.4},
    {"twist": [0.005, 0.005, 0.0, 0.0, 0.0, 0.0], "window_active": False, "window_weight": 0.0},
]

#: Setups a batch may mix: resolvers, parameter blocks (0.0 and -0.0 are different margins),
#: tightened limits, v_s, control periods and gains.
SETUPS = [
    {"resolver": "pinv"},
    {"resolver": "gpm"},
    {"resolver": "qp"},
    {"resolver": "qp", "qp": {"margin": 0.2}},
    {"resolver": "qp", "qp": {"margin": 0.0}},
    {"resolver": "qp", "qp": {"margin": -0.0}},
    {"resolver": "qp", "limits": {"velocity": [0.05] * 7}},
    {"resolver": "qp", "stribeck_velocity": 0.005},
    {"resolver": "qp", "control_period": 0.05, "position_limit_gain": 0.5},
]


def _mixed_batch() -> list[dict]:
    """Every setup with every state, interleaved so that entries sharing a setup are not adjacent."""
    return [{**resolve_body(), **setup, **state} for state in STATES for setup in SETUPS]


def _without_wall_time(answer: dict) -> dict:
    """``answer`` without ``solve_time_us``: a wall time, different on every run of the same solve."""
    return {**answer, "diagnostics": {k: v for k, v in answer["diagnostics"].items() if k != "solve_time_us"}}


def test_a_mixed_batch_answers_every_entry_as_v1_resolve_does():
    bodies = _mixed_batch()
    with make_client() as client:
        response = client.post("/v1/resolve/batch", json={"requests": bodies})
        assert response.status_code == 200, response.text
        singles = [client.post("/v1/resolve", json=body) for body in bodies]
    results = response.json()["results"]
    assert len(results) == len(bodies)
    for i, (result, single) in enumerate(zip(results, singles)):
        assert single.status_code == 200, single.text
        # Bit for bit: JSON floats round-trip exactly, so equal dicts are equal doubles.
        assert _without_wall_time(result) == _without_wall_time(single.json()), f"requests[{i}]"


def test_entries_sharing_a_setup_build_it_once(monkeypatch):
    built = []
    step_setup = resolve_router.step_setup

    def counting(model, request, field_prefix="", time_limit=None):
        built.append(field_prefix)
        return step_setup(model, request, field_prefix, time_limit)

    monkeypatch.setattr(resolve_router, "step_setup", counting)
    with make_client() as client:
        response = client.post("/v1/resolve/batch", json={"requests": _mixed_batch()})
    assert response.status_code == 200, response.text
    # One per distinct setup, named by the first entry that has it.
    assert built == [f"requests[{i}]." for i in range(len(SETUPS))]


def test_setup_keys_tell_apart_what_compares_equal_in_python():
    requests = BatchRequest.model_validate({"requests": [
        resolve_body("qp", qp={"margin": 0.0}), resolve_body("qp", qp={"margin": -0.0}),
        resolve_body("qp", qp={"margin": 0.0}, q=[0.1] * 7), resolve_body("gpm"),
    ]}).requests
    keys = [resolve_router.setup_key(request) for request in requests]
    assert keys[0] != keys[1]  # 0.0 == -0.0, but they are different numbers
    assert keys[0] == keys[2]  # the state is no part of the setup
    assert keys[3] != keys[0]
    # a top-level float alike: one ulp apart is another setup
    one_ulp = BatchRequest.model_validate({"requests": [
        resolve_body("qp", control_period=0.1), resolve_body("qp", control_period=math.nextafter(0.1, 1.0)),
    ]}).requests
    assert resolve_router.setup_key(one_ulp[0]) != resolve_router.setup_key(one_ulp[1])


@pytest.mark.parametrize(("bodies", "field"), [
    # A block first met at entry 2 is refused naming entry 2, after a good entry with another block.
    ([resolve_body("qp", qp={"margin": 0.2}), resolve_body("qp"), resolve_body("qp", qp={"margin": 20.0})],
     "requests[2].qp.margin"),
    # A loosened limit shared by entries 1 and 2 is refused naming entry 1, the first to carry it.
    ([resolve_body("qp"), resolve_body("qp", limits={"velocity": [10.0] * 7}),
      resolve_body("qp", limits={"velocity": [10.0] * 7})], "requests[1].limits.velocity"),
])
def test_a_bad_setup_is_refused_naming_the_first_entry_with_it(bodies, field):
    with make_client() as client:
        response = client.post("/v1/resolve/batch", json={"requests": bodies})
    assert response.status_code == 422, response.text
    assert field in [error["field"] for error in response.json()["errors"]]


def _resolution_series(client) -> dict[str, float]:
    """The resolution and fallback counters and the solve-time counts of /metrics, by series (the
    histogram's buckets and sum hold wall times, different on every run)."""
    text = client.get("/metrics").text
    names = ("stribeck_resolutions_total", "stribeck_resolver_fallbacks_total", "stribeck_resolver_solve_seconds_count")
    return {series: float(value) for series, _, value in (line.rpartition(" ") for line in text.splitlines())
            if series.startswith(names)}


def test_a_batch_counts_its_entries_as_single_requests_would():
    bodies = _mixed_batch()
    with make_client() as batched:
        assert batched.post("/v1/resolve/batch", json={"requests": bodies}).status_code == 200
        from_batch = _resolution_series(batched)
    with make_client() as one_by_one:
        for body in bodies:
            assert one_by_one.post("/v1/resolve", json=body).status_code == 200
        from_singles = _resolution_series(one_by_one)
    assert sum(v for k, v in from_batch.items() if k.startswith("stribeck_resolutions_total")) == len(bodies)
    assert from_batch == from_singles
