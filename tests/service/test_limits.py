"""Body size limit: declared Content-Length and streamed (chunked) bodies."""

from tests.service.conftest import make_client, resolve_body


def test_declared_length_over_the_limit_is_413_before_reading(client):
    response = client.post("/v1/kinematics", content=b"x" * ((1 << 20) + 1), headers={"content-type": "application/json"})
    assert response.status_code == 413
    assert response.json()["errors"][0]["field"] == "body"
    assert "1048576" in response.json()["detail"]


def test_streamed_body_over_the_limit_is_413():
    def chunks():
        for _ in range(40):
            yield b" " * 1024

    with make_client(max_body_bytes=16 * 1024) as client:
        response = client.post("/v1/resolve", content=chunks(), headers={"content-type": "application/json"})
        assert response.status_code == 413, response.text
        assert response.headers["content-type"] == "application/problem+json"
        assert client.post("/v1/resolve", json=resolve_body()).status_code == 200


def test_body_under_the_limit_passes():
    with make_client(max_body_bytes=4096) as client:
        assert client.post("/v1/resolve", json=resolve_body()).status_code == 200
