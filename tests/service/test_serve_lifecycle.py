"""``stribeck serve`` and ``make serve`` as an operator meets them: one line when the service
answers, an access log a flag away, and exit status 0 after a graceful drain on SIGTERM or
Ctrl-C (SIGINT), also when ``make serve`` started it."""

import concurrent.futures
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from tests.service.conftest import REPO, STRIBECK, LiveServer, free_port

READY = "listening on http://127.0.0.1:{port} — docs at /docs"
RESOLVE = {"resolver": "pinv", "q": [0.3] * 7, "dq": [0.01] * 7, "twist": [0.01, 0, 0, 0, 0, 0]}


def _wait_for_line(read, text: str, timeout: float = 60) -> str:
    deadline, seen = time.monotonic() + timeout, ""
    while time.monotonic() < deadline:
        seen = read()
        if text in seen:
            return seen
        time.sleep(0.1)
    raise AssertionError(f"{text!r} not logged in {timeout} s:\n{seen}")


@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_serve_says_when_it_listens_and_exits_0_after_draining(stop, tmp_path):
    log = tmp_path / "serve.log"
    port = free_port()
    with log.open("wb") as out:
        process = subprocess.Popen([str(STRIBECK), "serve", "--host", "127.0.0.1", "--port", str(port)],
                                   cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    try:
        text = _wait_for_line(log.read_text, READY.format(port=port))
        assert text.count("listening on") == 1
        # The line comes once the service answers: a request right after it succeeds.
        assert httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=10).status_code == 200
        # A run in flight when the signal comes is answered before the process ends: SIGTERM stops
        # it at its next step with a 503 problem, Ctrl-C lets it finish (uvicorn's drain).
        url = f"http://127.0.0.1:{port}"
        with concurrent.futures.ThreadPoolExecutor(1) as executor:
            pending = executor.submit(httpx.post, url + "/v1/simulate?max_points=2",
                                      json={"resolver": "pinv", "duration": 400.0}, timeout=120)
            deadline = time.monotonic() + 30
            while "stribeck_jobs_running 1.0" not in httpx.get(url + "/metrics").text:
                assert time.monotonic() < deadline and not pending.done(), "the run never started"
                time.sleep(0.02)
            process.send_signal(stop)
            assert process.wait(60) == 0
            answer = pending.result()
        assert answer.status_code == (503 if stop == signal.SIGTERM else 200), answer.text
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    output = log.read_text()
    assert "Traceback" not in output and "KeyboardInterrupt" not in output
    assert output.rstrip().endswith("stopped: drained, exit status 0")


def test_access_log_is_a_flag_away():
    quiet = LiveServer()
    try:
        httpx.post(quiet.url + "/v1/resolve", json=RESOLVE, timeout=10).raise_for_status()
    finally:
        assert quiet.stop() == 0
    assert '"POST /v1/resolve HTTP/1.1" 200' not in quiet.output()
    chatty = LiveServer(args=("--access-log",))
    try:
        httpx.post(chatty.url + "/v1/resolve", json=RESOLVE, timeout=10).raise_for_status()
    finally:
        assert chatty.stop() == 0
    output = chatty.output()
    assert '"POST /v1/resolve HTTP/1.1" 200' in output
    assert "INFO" in output.split('"POST /v1/resolve')[0].splitlines()[-1]


def _fake_venv(root: Path) -> Path:
    """A venv directory for ``make VENV=...`` whose ``stribeck`` and ``python`` are this test run's,
    marked installed (markers newer than every install input), so make installs nothing."""
    venv = root / "venv"
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").symlink_to(sys.executable)
    (venv / "bin" / "stribeck").symlink_to(STRIBECK)
    for marker in (".installed", ".installed-runtime"):
        (venv / "bin" / marker).touch()  # now: after every file of the checkout
    return venv


def _make(*args: str) -> list[str]:
    return ["make", "--no-print-directory", "-C", str(REPO), *args]


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
@pytest.mark.parametrize("how", ["SIGTERM to the server", "Ctrl-C to the terminal's process group"])
def test_make_serve_drains_and_the_server_exits_0(how, tmp_path):
    """SIGTERM to the server: make exits 0 too. Ctrl-C reaches make as well, and GNU make, once its
    child is done, ends itself by the same signal (status 130, silently) unless it had already
    reaped the drained server; the server drains and exits 0, which its last log line says. Either
    way, no "make: *** ..." message."""
    venv = _fake_venv(tmp_path)
    port = free_port()
    log = tmp_path / "make.log"
    with log.open("wb") as out:
        make = subprocess.Popen(_make("serve", f"VENV={venv}", f"PORT={port}"), stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        _wait_for_line(log.read_text, READY.format(port=port))
        if how.startswith("SIGTERM"):
            # exec in the recipe: make's child is the server itself, not a shell around it.
            (server_pid,) = subprocess.run(["pgrep", "-P", str(make.pid)], capture_output=True, text=True, check=True).stdout.split()
            assert Path(f"/proc/{server_pid}/cmdline").read_bytes().split(b"\0")[1].endswith(b"stribeck")
            os.kill(int(server_pid), signal.SIGTERM)
        else:
            os.killpg(make.pid, signal.SIGINT)
        status = make.wait(60)
    finally:
        if make.poll() is None:
            os.killpg(make.pid, signal.SIGKILL)
            make.wait()
    output = log.read_text()
    if how.startswith("SIGTERM"):
        assert status == 0, output
    else:
        # make ends itself by SIGINT if the signal reaches it while the server is still running;
        # when the server has already drained and exited (a loaded machine), make has reaped it
        # and exits 0. Either way the server drained and make printed nothing alarming.
        assert status in (0, -signal.SIGINT), output
    assert "stopped: drained, exit status 0" in output
    assert "***" not in output and "Traceback" not in output


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_make_serve_installs_the_runtime_only_and_make_test_adds_the_extras(tmp_path):
    """make's own plan (dry run) for a fresh venv, one made by ``make serve``, one by ``make test``."""
    venv = tmp_path / "venv"

    def plan(target: str) -> str:
        return subprocess.run(_make("-n", target, f"VENV={venv}"), capture_output=True, text=True, check=True).stdout

    fresh = plan("serve")
    assert "-m venv" in fresh and "pip install -c docker/constraints.txt -e ." in fresh
    assert "[test,bench" not in fresh
    # As `make serve` leaves it: the runtime marker only. make test must add the extras.
    (venv / "bin").mkdir(parents=True)
    (venv / "bin" / "python").symlink_to(sys.executable)
    (venv / "bin" / ".installed-runtime").touch()
    assert "pip install" not in plan("serve")
    served_then_tested = plan("test")
    assert "-e '.[all,test,bench,ray]'" in served_then_tested and "-m venv" not in served_then_tested
    # As `make test` leaves it: both markers. Serving installs nothing more.
    (venv / "bin" / ".installed").touch()
    assert "pip install" not in plan("serve") and "pip install" not in plan("test")


#: Variables that choose make serve's address, and make's own, which an outer make (make test)
#: passes down: none of them may leak into the runs below from the test's environment.
ADDRESS_VARIABLES = ("HOST", "PORT", "STRIBECK_HOST", "STRIBECK_PORT", "MAKEFLAGS", "MFLAGS", "MAKELEVEL")


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
@pytest.mark.parametrize("given, listens", [
    ({"HOST": "127.0.0.2", "PORT": "a"}, ("127.0.0.2", "a")),
    ({"STRIBECK_HOST": "127.0.0.3", "STRIBECK_PORT": "a"}, ("127.0.0.3", "a")),
    ({"PORT": "a", "STRIBECK_PORT": "b", "STRIBECK_HOST": "127.0.0.2"}, ("127.0.0.2", "a")),
], ids=["HOST+PORT", "STRIBECK_HOST+STRIBECK_PORT", "PORT wins over STRIBECK_PORT"])
def test_make_serve_listens_where_the_environment_says(given, listens, tmp_path):
    """Environment variables only (as a hosting platform sets PORT): the server answers on that
    address and nowhere else on loopback. Ports "a" and "b" stand for two free ports."""
    ports = {"a": str(free_port()), "b": str(free_port())}
    env = {k: v for k, v in os.environ.items() if k not in ADDRESS_VARIABLES}
    env.update({name: ports.get(value, value) for name, value in given.items()})
    host, port = listens[0], ports[listens[1]]
    log = tmp_path / "make.log"
    with log.open("wb") as out:
        make = subprocess.Popen(_make("serve", f"VENV={_fake_venv(tmp_path)}"), env=env, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        _wait_for_line(log.read_text, f"listening on http://{host}:{port} — docs at /docs")
        assert httpx.get(f"http://{host}:{port}/healthz", timeout=5).status_code == 200
        if host != "127.0.0.1":
            with pytest.raises(httpx.ConnectError):
                httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=5)
    finally:
        os.killpg(make.pid, signal.SIGTERM)
        try:
            make.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(make.pid, signal.SIGKILL)
            make.wait()


PAPER_ARM = (REPO / "solvers" / "robots" / "paper_arm.toml").read_text()


@pytest.mark.parametrize("change, names", [
    (("stribeck_velocity = 3.4906585039886593e-3", "stribeck_velocity = -1.0"), "stribeck_velocity must be positive"),
    (("[base]\nmass = 1.0e5", "[base]\nmas = 1.0e5"), "base: unknown key 'mas'"),
    (('name = "paper_arm"', 'name = "paper_arm'), "invalid TOML"),
], ids=["bad value", "misspelt key", "bad TOML"])
def test_a_bad_robot_file_at_start_up_is_one_line_naming_file_and_key_and_status_2(change, names, tmp_path):
    old, new = change
    assert old in PAPER_ARM
    robot = tmp_path / "broken_arm.toml"
    robot.write_text(PAPER_ARM.replace(old, new).replace('name = "paper_arm"', 'name = "broken_arm"'))
    done = subprocess.run([str(STRIBECK), "serve", "--port", str(free_port())], cwd=REPO, capture_output=True, text=True,
                          env={**os.environ, "STRIBECK_ROBOT_FILES": f"{REPO / 'tests/robots/panda.toml'},{robot}"},
                          timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert done.stdout == "" and "Traceback" not in done.stderr
    (line,) = done.stderr.splitlines()
    assert line.startswith("stribeck serve: STRIBECK_ROBOT_FILES: broken_arm.toml: ") and names in line, line


def _catches_sigterm(pid: int) -> bool:
    """Whether the process has a SIGTERM handler installed (Linux /proc: the SigCgt mask)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False


def test_sigterm_while_starting_up_ends_with_status_0(tmp_path):
    """A stop asked for before the service is up (the models load, the resolvers warm up) is not a
    failure either: status 0, no traceback."""
    log = tmp_path / "serve.log"
    with log.open("wb") as out:
        process = subprocess.Popen([str(STRIBECK), "serve", "--host", "127.0.0.1", "--port", str(free_port())],
                                   cwd=REPO, stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while not _catches_sigterm(process.pid):  # serve has installed its handler
            assert process.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.005)
        process.send_signal(signal.SIGTERM)
        assert process.wait(60) == 0, log.read_text()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert "Traceback" not in log.read_text()


SWALLOWED_STOP = """
import gc, os, signal, sys, weakref
from service import cli

cli._exit_normally_on_stop_signals()

class Thing:
    pass

thing = Thing()
# the stop arrives while Python runs a weakref callback, whose exceptions it only reports
watch = weakref.ref(thing, lambda ref: os.kill(os.getpid(), signal.SIGTERM) or sum(range(1000)))
del thing
gc.collect()
print("start-up went on, pending:", cli._pending_stops)

received = []
signal.signal(signal.SIGTERM, lambda signum, frame: received.append(signum))  # uvicorn's handler
cli._resend_swallowed_stop()
print("uvicorn received:", received, "pending:", cli._pending_stops)
"""


def test_a_stop_swallowed_during_start_up_is_sent_again_to_uvicorn_without_a_traceback():
    """The handler's SystemExit raised inside a finaliser is lost (Python only reports it); the
    stop is kept and sent again once another handler (uvicorn's) is in place."""
    done = subprocess.run([sys.executable, "-c", SWALLOWED_STOP], cwd=REPO, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [f"start-up went on, pending: [{int(signal.SIGTERM)}]",
                                        f"uvicorn received: [{int(signal.SIGTERM)}] pending: []"]
    assert "Traceback" not in done.stderr and "Exception ignored" not in done.stderr, done.stderr
