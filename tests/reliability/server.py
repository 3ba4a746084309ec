"""A real ``stribeck serve`` (uvicorn) on 127.0.0.1 in a subprocess, for tests and the load test.

Unlike the in-process test client, this exercises what only a real server does: HTTP parsing
(malformed bytes, chunked bodies, Content-Length), uvicorn's signal handling and graceful
shutdown, and the process's own memory. Output goes to a log file, not a pipe, so a chatty server
can never block on a full pipe; tests read the file (e.g. to prove the API key is never logged).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]
STRIBECK = Path(sys.executable).with_name("stribeck")
HOST = "127.0.0.1"  # load and fuzz traffic never leaves the machine


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


class LocalServer:
    """``stribeck serve --host 127.0.0.1`` with extra ``STRIBECK_*`` settings in ``env``.

    Use as a context manager; :meth:`stop` sends SIGTERM (uvicorn's graceful shutdown) and only
    kills the process if it has not exited after ``timeout`` seconds.
    """

    def __init__(self, env: dict[str, str] | None = None, args: tuple[str, ...] = (), startup_timeout: float = 60.0):
        self.port = free_port()
        self.url = f"http://{HOST}:{self.port}"
        self.env = {**os.environ, **(env or {})}
        self.args = args
        self.startup_timeout = startup_timeout
        self.log_path = Path(tempfile.mkstemp(prefix="stribeck-server-", suffix=".log")[1])
        self.process: subprocess.Popen | None = None

    def start(self) -> "LocalServer":
        log = self.log_path.open("wb")
        self.process = subprocess.Popen(
            [str(STRIBECK), "serve", "--host", HOST, "--port", str(self.port), *self.args],
            cwd=REPO, env=self.env, stdout=log, stderr=subprocess.STDOUT,
        )
        log.close()
        deadline = time.monotonic() + self.startup_timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited early ({self.process.returncode}):\n{self.log()}")
            try:
                if httpx.get(self.url + "/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"server did not become healthy in {self.startup_timeout} s:\n{self.log()}")

    @property
    def pid(self) -> int:
        assert self.process is not None
        return self.process.pid

    def terminate(self) -> None:
        """SIGTERM only (the caller watches what happens next)."""
        assert self.process is not None
        self.process.send_signal(signal.SIGTERM)

    def wait(self, timeout: float) -> int | None:
        """The exit code, or None if the process is still running after ``timeout`` s."""
        assert self.process is not None
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout: float = 30.0) -> int:
        if self.process is None:
            return 0
        if self.process.poll() is None:
            self.terminate()
            if self.wait(timeout) is None:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def rss_bytes(self) -> int:
        """Resident set size of the server process (Linux /proc)."""
        for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
        raise RuntimeError("no VmRSS in /proc status")

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def __enter__(self) -> "LocalServer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
        self.log_path.unlink(missing_ok=True)
