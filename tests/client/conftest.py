"""A real server on 127.0.0.1 for the client's tests (the reliability suite's LocalServer), with an
API key, so every call also proves the client sends it."""

import tempfile

import pytest

from tests.reliability.server import LocalServer

API_KEY = "client-test-key"


@pytest.fixture(scope="session")
def keyed_server():
    env = {
        "STRIBECK_API_KEY": API_KEY,
        "STRIBECK_DATA_DIR": tempfile.mkdtemp(prefix="stribeck-client-data-"),
        "STRIBECK_MAX_SIMULATION_STEPS": "50000",
        "STRIBECK_SWEEP_WORKERS": "1",
    }
    with LocalServer(env) as server:
        yield server
