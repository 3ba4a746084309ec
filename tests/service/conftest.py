import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings
from tests.conftest import PAPER_Q0

REPO = Path(__file__).resolve().parents[2]
STRIBECK = Path(sys.executable).with_name("stribeck")


def resolve_body(resolver: str = "pinv", **changes) -> dict:
    """A valid /v1/resolve body at the paper's initial pose (slow joints, a small twist)."""
    body = {
        "resolver": resolver,
        "q": PAPER_Q0.tolist(),
        "dq": [0.002, -0.001, 0.0015, 0.0005, -0.002, 0.001, 0.0],
        "twist": [0.01, -0.005, 0.002, 0.001, 0.0, -0.002],
    }
    body.update(changes)
    return body


@pytest.fixture(scope="session")
def app():
    return create_app(Settings())


@pytest.fixture(scope="session")
def client(app):
    with TestClient(app, raise_server_exceptions=False) as test_client:
        yield test_client


def make_client(**settings) -> TestClient:
    """A client over a fresh app with these settings (the caller enters it with ``with``)."""
    return TestClient(create_app(Settings(**settings)), raise_server_exceptions=False)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class LiveServer:
    """``stribeck serve`` on 127.0.0.1 in a subprocess, stopped by SIGTERM."""

    def __init__(self, env: dict | None = None, args: tuple[str, ...] = ()):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        environment = {**os.environ, **(env or {})}
        self.process = subprocess.Popen(
            [str(STRIBECK), "serve", "--host", "127.0.0.1", "--port", str(self.port), *args],
            cwd=REPO, env=environment, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited early: {self.process.stdout.read().decode()}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                time.sleep(0.2)
        self.stop()
        raise RuntimeError("server did not become healthy in 60 s")

    def stop(self, timeout: float = 30) -> int:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def output(self) -> str:
        return self.process.stdout.read().decode(errors="replace") if self.process.stdout else ""


@pytest.fixture(scope="session")
def live_server():
    server = LiveServer()
    yield server
    server.stop()


def finite_everywhere(value) -> bool:
    """No NaN/inf anywhere in a decoded JSON value (null is allowed)."""
    if isinstance(value, float):
        return bool(np.isfinite(value))
    if isinstance(value, dict):
        return all(finite_everywhere(v) for v in value.values())
    if isinstance(value, list):
        return all(finite_everywhere(v) for v in value)
    return True
