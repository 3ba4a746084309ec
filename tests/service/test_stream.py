"""WebSocket /v1/stream: sessions, their frames, their bounds and their end."""

from __future__ import annotations

import contextlib
import json
import signal
import threading
import time

import numpy as np
import pytest
from starlette.testclient import WebSocketDenialResponse
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from schemas.stream import StreamAnswer, StreamError, StreamOpened
from tests.service.conftest import LiveServer, make_client, resolve_body

STEP = {key: resolve_body()[key] for key in ("q", "dq", "twist")}
OPEN_QP = {"resolver": "qp"}


def _open(ws, frame=OPEN_QP) -> dict:
    ws.send_text(json.dumps(frame))
    return ws.receive_json()


def test_a_session_opens_with_its_settings_and_answers_each_step_in_order(client):
    with client.websocket_connect("/v1/stream") as ws:
        opened = _open(ws, {"resolver": "qp", "qp": {"margin": 0.2}, "control_period": 0.01})
        StreamOpened.model_validate(opened)
        settings = opened["opened"]
        assert settings["resolver"] == "qp" and settings["control_period"] == 0.01
        assert settings["parameters"]["margin"] == 0.2 and settings["stribeck_velocity"] == pytest.approx(3.4907e-3, rel=1e-4)
        for k in range(3):
            ws.send_text(json.dumps(STEP))
            answer = ws.receive_json()
            StreamAnswer.model_validate(answer)
            assert answer["k"] == k
        ws.send_text(json.dumps({"steps": [STEP, STEP]}))
        assert [r["k"] for r in ws.receive_json()["results"]] == [3, 4]


def test_a_step_answer_is_the_resolve_body_plus_k(client):
    """The first step of a session is one independent step: /v1/resolve's answer, every field."""
    rest = client.post("/v1/resolve", json={**resolve_body("gpm")}).json()
    with client.websocket_connect("/v1/stream") as ws:
        _open(ws, {"resolver": "gpm"})
        ws.send_text(json.dumps(STEP))
        answer = ws.receive_json()
    assert answer.pop("k") == 0
    answer["diagnostics"].pop("solve_time_us")
    rest["diagnostics"].pop("solve_time_us")
    assert answer == rest


@pytest.mark.parametrize("frame,field", [
    ({**STEP, "q": [0.0, 1.0]}, "q"),
    ({**STEP, "twist": [0.0] * 5}, "twist"),
    ({**STEP, "window_weight": 1.5}, "window_weight"),
    ({**STEP, "robot": "paper_arm"}, "robot"),  # the robot is the session's
    ({"steps": [STEP, {**STEP, "dq": "fast"}]}, "steps[1].dq"),
    ("not json", "body"),
])
def test_an_invalid_step_is_an_error_naming_the_field_and_does_not_count(client, frame, field):
    with client.websocket_connect("/v1/stream") as ws:
        _open(ws)
        ws.send_text(json.dumps(STEP))
        assert ws.receive_json()["k"] == 0
        ws.send_text(frame if isinstance(frame, str) else json.dumps(frame))
        error = ws.receive_json()
        StreamError.model_validate(error)
        assert error["error"]["status"] in (400, 422)
        assert field in [e["field"] for e in error["error"]["errors"]], error
        ws.send_text(json.dumps(STEP))
        assert ws.receive_json()["k"] == 1  # the session is still open, k did not advance


@pytest.mark.parametrize("frame,field", [
    ({"resolver": "nope"}, "resolver"),
    ({"resolver": "qp", "qp": {"margin": -1}}, "qp.margin"),
    ({"resolver": "gpm", "qp": {}}, "qp"),
    ({"resolver": "qp", "robot": "no_such_arm"}, "robot"),
    ({"resolver": "qp", "limits": {"velocity": [100.0] * 7}}, "limits.velocity"),
    ({"resolver": "qp", "q": STEP["q"]}, "q"),  # a state in the opening frame
])
def test_an_invalid_opening_frame_is_an_error_then_close_1008(client, frame, field):
    with client.websocket_connect("/v1/stream") as ws:
        error = _open(ws, frame)
        assert field in [e["field"] for e in error["error"]["errors"]], error
        with pytest.raises(WebSocketDisconnect) as closed:
            ws.receive_json()
    assert closed.value.code == 1008


def test_two_sessions_do_not_share_state(client):
    """The preview policy's plan depends on the session's history: interleaving two sessions'
    steps gives each the answers it gets alone."""
    opening = {"resolver": "qp", "qp": {"sign_policy": "preview"}}
    rng = np.random.default_rng(3)
    paths = [[{**STEP, "twist": (np.array(STEP["twist"]) * (1 + 0.05 * k) * scale).tolist()} for k in range(30)]
             for scale in (1.0, -2.0)]
    alone = []
    for path in paths:
        with client.websocket_connect("/v1/stream") as ws:
            _open(ws, opening)
            ws.send_text(json.dumps({"steps": path}))
            alone.append([r["dq"] for r in ws.receive_json()["results"]])
    with client.websocket_connect("/v1/stream") as first, client.websocket_connect("/v1/stream") as second:
        _open(first, opening)
        _open(second, opening)
        together = [[], []]
        for k in range(30):
            for i in rng.permutation(2):
                ws = (first, second)[i]
                ws.send_text(json.dumps(paths[i][k]))
                together[i].append(ws.receive_json()["dq"])
    assert together == alone
    assert alone[0] != alone[1]


def test_too_many_streams_are_refused_with_503_and_retry_after():
    with make_client(max_streams=2) as client:
        with client.websocket_connect("/v1/stream") as a, client.websocket_connect("/v1/stream") as b:
            _open(a), _open(b)
            with pytest.raises(WebSocketDenialResponse) as refused:
                with client.websocket_connect("/v1/stream"):
                    pass
            assert refused.value.status_code == 503 and refused.value.headers["retry-after"] == "1"
            assert refused.value.json()["errors"][0]["type"] == "too_many_streams"
        with client.websocket_connect("/v1/stream") as c:  # the closed sessions made room
            assert "opened" in _open(c)


def test_an_idle_session_closes_with_1001():
    with make_client(stream_idle_seconds=0.3) as client:
        with client.websocket_connect("/v1/stream") as ws:
            _open(ws)
            started = time.monotonic()
            with pytest.raises(WebSocketDisconnect) as closed:
                ws.receive_json()
            assert closed.value.code == 1001 and 0.25 <= time.monotonic() - started < 5


def test_a_bad_key_is_refused_at_the_upgrade_and_a_good_one_opens():
    with make_client(api_key="secret-key") as client:
        for headers in ({}, {"Authorization": "Bearer wrong"}):
            with pytest.raises(WebSocketDenialResponse) as refused:
                with client.websocket_connect("/v1/stream", headers=headers):
                    pass
            assert refused.value.status_code == 401
            assert refused.value.json()["errors"][0]["field"] == "Authorization"
        with client.websocket_connect("/v1/stream", headers={"X-API-Key": "secret-key"}) as ws:
            assert "opened" in _open(ws)


def test_each_step_takes_a_token_of_the_key_rate_limit():
    with make_client(api_key="k", rate_limit_per_second=0.01, rate_limit_burst=4) as client:
        with client.websocket_connect("/v1/stream", headers={"X-API-Key": "k"}) as ws:  # the upgrade: 1 token
            _open(ws)
            answers = []
            for _ in range(4):
                ws.send_text(json.dumps(STEP))
                answers.append(ws.receive_json())
    assert [a.get("k") for a in answers[:3]] == [0, 1, 2]
    assert answers[3]["error"]["status"] == 429


# -- a real server: uvicorn's WebSocket protocol, shutdown, several workers ----------------------

def _ws_url(server: LiveServer) -> str:
    return server.url.replace("http://", "ws://") + "/v1/stream"


def _live_open(ws, frame=OPEN_QP) -> dict:
    ws.send(json.dumps(frame))
    return json.loads(ws.recv(timeout=10))


def test_sigterm_closes_every_session_with_1001_after_the_steps_it_answered():
    server = LiveServer()
    try:
        stack = contextlib.ExitStack()
        sessions = [stack.enter_context(connect(_ws_url(server), open_timeout=10)) for _ in range(3)]
        for ws in sessions:
            _live_open(ws)
        answered = []

        def drive(ws, log):
            try:
                while True:
                    ws.send(json.dumps(STEP))
                    log.append(json.loads(ws.recv(timeout=10))["k"])
            except ConnectionClosed as exc:
                log.append(exc.rcvd.code if exc.rcvd is not None else None)

        threads = []
        for ws in sessions:
            log = []
            answered.append(log)
            threads.append(threading.Thread(target=drive, args=(ws, log), daemon=True))
            threads[-1].start()
        time.sleep(1.0)
        server.process.send_signal(signal.SIGTERM)
        for thread in threads:
            thread.join(20)
        assert server.process.wait(30) == 0
        stack.close()
    finally:
        server.stop()
    for log in answered:
        *steps, code = log
        assert code == 1001, log[-5:]
        assert len(steps) > 3 and steps == list(range(len(steps)))  # every answered step arrived, in order


def test_sessions_work_with_two_workers():
    """Each session lives in the worker that accepted it: six sessions over two workers each keep
    their own count of steps."""
    server = LiveServer(args=("--workers", "2"))
    try:
        with contextlib.ExitStack() as stack:
            sessions = [stack.enter_context(connect(_ws_url(server), open_timeout=10)) for _ in range(6)]
            for ws in sessions:
                assert "opened" in _live_open(ws, {"resolver": "qp", "qp": {"sign_policy": "preview"}})
            for k in range(5):
                for ws in sessions:
                    ws.send(json.dumps(STEP))
                    assert json.loads(ws.recv(timeout=10))["k"] == k
    finally:
        assert server.stop() == 0


def test_over_uvicorn_a_bad_key_is_401_and_closed_sessions_free_their_connection():
    """The upgraded connection stays counted while its session lives and is freed when it ends:
    with room for 4 connections, 20 sessions one after the other, then 4 at once, all open."""
    server = LiveServer(env={"STRIBECK_API_KEY": "k", "STRIBECK_MAX_CONNECTIONS": "4"})
    try:
        with pytest.raises(InvalidStatus) as refused:
            with connect(_ws_url(server), open_timeout=10):
                pass
        assert refused.value.response.status_code == 401
        assert json.loads(refused.value.response.body)["errors"][0]["field"] == "Authorization"
        key = {"X-API-Key": "k"}
        for _ in range(20):
            with connect(_ws_url(server), open_timeout=10, additional_headers=key) as ws:
                assert "opened" in _live_open(ws)
        with contextlib.ExitStack() as stack:
            sessions = [stack.enter_context(connect(_ws_url(server), open_timeout=10, additional_headers=key))
                        for _ in range(4)]
            for ws in sessions:
                assert "opened" in _live_open(ws)
            with pytest.raises(InvalidStatus) as busy:  # a fifth connection is over the bound
                with connect(_ws_url(server), open_timeout=10, additional_headers=key):
                    pass
            assert busy.value.response.status_code == 503
    finally:
        assert server.stop() == 0
