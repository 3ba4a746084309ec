"""The ``stribeck`` console script: ``serve`` (this package) plus ``simulate`` / ``compare`` / ``band``
(registered by :mod:`service.simulation_cli`).

``serve`` flags are written into the ``STRIBECK_*`` environment variables read by
:class:`service.settings.Settings`, so the app (and every worker process) sees one configuration.
The API key is deliberately not a flag: command lines are visible to every local user (``ps``);
set ``STRIBECK_API_KEY`` instead.

``serve`` logs one line once the service answers (``listening on http://HOST:PORT — docs at
/docs``), and ends with exit status 0 on SIGTERM or Ctrl-C after uvicorn's graceful drain: a stop
that was asked for is not a failure.
"""

from __future__ import annotations

import argparse
import copy
import http.client
import logging
import os
import shutil
import signal
import sys
import tempfile
import threading
from collections.abc import Sequence

from pydantic import ValidationError

from .settings import Settings
from .version import package_version

#: prometheus_client's multiprocess directory (service.metrics.MULTIPROCESS_DIR_ENV, repeated so that
#: parsing the flags does not import the metrics module, prometheus_client and starlette).
METRICS_DIR_ENV = "PROMETHEUS_MULTIPROC_DIR"

log = logging.getLogger("stribeck.serve")


def _logging_config(settings: Settings) -> dict:
    """uvicorn's logging configuration (its documented ``log_config``) with our levels: uvicorn's
    own messages at ``log_level``, one access line per request at info when ``access_log`` is on,
    and this module's start-up line."""
    from uvicorn.config import LOGGING_CONFIG

    config = copy.deepcopy(LOGGING_CONFIG)
    loggers = config["loggers"]
    loggers["uvicorn"]["level"] = loggers["uvicorn.error"]["level"] = settings.log_level.upper()
    loggers["uvicorn.access"]["level"] = "INFO" if settings.access_log else "WARNING"
    loggers[log.name] = {"handlers": ["default"], "level": "INFO", "propagate": False}
    return config


def _announce_when_ready(host: str, port: int, stop: threading.Event) -> None:
    """Log the start-up line once GET /healthz answers (whichever worker takes it), or give up
    when ``stop`` is set; meanwhile send again a stop signal that start-up swallowed
    (:func:`_resend_swallowed_stop`). With port 0 the port is not known here, so nothing is logged."""
    probe = "127.0.0.1" if host in ("0.0.0.0", "") else "::1" if host == "::" else host
    url_host = f"[{host}]" if ":" in host else host
    announced = port == 0
    while not stop.wait(0.05):
        _resend_swallowed_stop()
        if announced:
            if not _pending_stops:
                return
            continue
        connection = http.client.HTTPConnection(probe, port, timeout=2)
        try:
            connection.request("GET", "/healthz")
            if connection.getresponse().status == 200:
                log.info("listening on http://%s:%d — docs at /docs", url_host, port)
                announced = True
        except OSError:
            pass
        finally:
            connection.close()


#: stop signals received before uvicorn took the handlers over, not yet acted on
_pending_stops: list[int] = []


def _stop_requested(signum, frame) -> None:
    _pending_stops.append(signum)
    raise SystemExit(0)


def _resend_swallowed_stop() -> None:
    """A stop signal whose ``SystemExit`` was swallowed is sent again once uvicorn handles signals.

    Python runs a signal handler between any two bytecodes of the main thread, also inside a
    callback whose exceptions the interpreter only prints (a weakref finaliser during the app's
    imports): the ``SystemExit`` of :func:`_stop_requested` is then lost and start-up goes on.
    Once uvicorn's handlers are in place (they are no longer ours), the signal sent again makes it
    drain and stop, which ends ``serve`` with status 0 as any other stop. (The lost exception is
    not printed either: :func:`_quiet_lost_stop`.)"""
    if _pending_stops and signal.getsignal(signal.SIGTERM) is not _stop_requested:
        os.kill(os.getpid(), _pending_stops.pop())
        _pending_stops.clear()


def _exit_normally_on_stop_signals() -> None:
    """SIGTERM and SIGINT end ``serve`` with status 0.

    uvicorn replaces these handlers while it runs (its graceful drain), then restores them and
    raises the signal again, so that they decide how the process ends: with Python's defaults,
    status 143 for SIGTERM. A signal before uvicorn takes over (while the models load) ends the
    start-up the same way."""
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, _stop_requested)
    sys.unraisablehook = _quiet_lost_stop


def _quiet_lost_stop(unraisable) -> None:
    """``sys.unraisablehook``: a stop's ``SystemExit`` lost in a finaliser is no error to print
    (it is sent again, :func:`_resend_swallowed_stop`); anything else goes to Python's hook."""
    if isinstance(unraisable.exc_value, SystemExit) and _pending_stops:
        return
    sys.__unraisablehook__(unraisable)


def _serve(args: argparse.Namespace) -> int:
    _flags_into_environment(args)
    try:
        settings = Settings()
    except ValidationError as exc:
        for error in exc.errors():
            field = ".".join(str(part) for part in error["loc"])
            where = f"{_setting_source(args, field)}: " if field else ""  # "": a rule across settings
            print(f"stribeck serve: {where}{error['msg']}", file=sys.stderr)
        return 2
    problem = _robot_files_problem(settings)
    if problem is not None:
        print(f"stribeck serve: STRIBECK_ROBOT_FILES: {problem}", file=sys.stderr)
        return 2

    import uvicorn

    # Workers share the socket, so a scrape of /metrics reaches any one of them: they keep their
    # metrics in prometheus_client's multiprocess files, which every worker's /metrics sums
    # (service.metrics). A directory the user set is theirs to keep; ours is fresh and removed.
    own_metrics_dir = None
    user_metrics_dir = os.environ.get(METRICS_DIR_ENV)
    if user_metrics_dir is not None and not os.path.isdir(user_metrics_dir):  # "" too: not a directory
        print(f"stribeck serve: {METRICS_DIR_ENV}: {user_metrics_dir!r} is not a directory", file=sys.stderr)
        return 2
    if settings.workers > 1 and user_metrics_dir is None:
        own_metrics_dir = tempfile.mkdtemp(prefix="stribeck-metrics-")
        os.environ[METRICS_DIR_ENV] = own_metrics_dir
    _exit_normally_on_stop_signals()
    finished = threading.Event()  # set when uvicorn returns: ends the announcement
    announcer = threading.Thread(target=_announce_when_ready, args=(settings.host, settings.port, finished),
                                 name="stribeck-announce", daemon=True)
    announcer.start()
    try:
        _run_uvicorn(uvicorn, settings)
    except SystemExit as exc:
        if exc.code not in (0, None):  # uvicorn's own start-up failure (status 3)
            raise
    finally:
        finished.set()
        if own_metrics_dir is not None:
            shutil.rmtree(own_metrics_dir, ignore_errors=True)
            os.environ.pop(METRICS_DIR_ENV, None)
    log.info("stopped: drained, exit status 0")
    return 0


def _flags_into_environment(args: argparse.Namespace) -> None:
    """The flags given, written into the ``STRIBECK_*`` variables that :class:`Settings` reads."""
    overrides = {
        "STRIBECK_HOST": args.host,
        "STRIBECK_PORT": args.port,
        "STRIBECK_WORKERS": args.workers,
        "STRIBECK_LOG_LEVEL": args.log_level,
    }
    for name, value in overrides.items():
        if value is not None:
            os.environ[name] = str(value)
    if args.access_log:
        os.environ["STRIBECK_ACCESS_LOG"] = "true"


def _robot_files_problem(settings: Settings) -> str | None:
    """What is wrong with the configured robot files, in one line, or None. Read here, before
    uvicorn imports the app, so that a bad file is one line and status 2, not the traceback of the
    app's import (the app reads the files again: a few ms)."""
    if not settings.robot_files:
        return None
    from .robots import robot_file_problem  # the robot files need the solver stack, which the flags do not

    return robot_file_problem(settings.robot_files)


def _run_uvicorn(uvicorn, settings: Settings) -> None:
    """Serve ``service.app:app`` until a stop signal, with the settings' address, workers and limits."""
    uvicorn.run(
        "service.app:app",
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        log_config=_logging_config(settings),
        access_log=settings.access_log,
        timeout_graceful_shutdown=settings.shutdown_grace_seconds,
        timeout_keep_alive=settings.keep_alive_timeout_seconds,
        # uvicorn's protocol with the request deadline and the connection bound (service.connections);
        # uvicorn's limit_concurrency stays off: service.admission answers 503 with Retry-After.
        http="service.connections:GuardedHttpProtocol",
        # /v1/stream: uvicorn's WebSocket protocol, keeping the upgraded connection counted
        # (service.connections); a frame is bounded like a request body.
        ws="service.connections:GuardedWebSocketProtocol",
        ws_max_size=settings.max_body_bytes,
        server_header=False,
    )


#: serve's flags, by the Settings field each one sets
SERVE_FLAGS = {"host": "--host", "port": "--port", "workers": "--workers", "log_level": "--log-level"}


def _setting_source(args: argparse.Namespace, field: str) -> str:
    """Where a setting's bad value came from: the flag when one was given, else its variable."""
    flag = SERVE_FLAGS.get(field)
    if flag is not None and getattr(args, field, None) is not None:
        return flag
    return f"STRIBECK_{field.upper()}"


def _simulation_unavailable(args: argparse.Namespace) -> int:
    print(f"stribeck {args.command}: the simulator (service.simulation_cli) is not installed in this build",
          file=sys.stderr)
    return 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="stribeck",
        description="Velocity-level redundancy resolution for free-floating space manipulators: run the HTTP "
        "service (serve) or simulate the paper's manoeuvre from the command line (simulate, compare).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    serve = subparsers.add_parser("serve", help="run the HTTP service (uvicorn)")
    serve.add_argument("--host", help="bind address (default 127.0.0.1; env STRIBECK_HOST)")
    serve.add_argument("--port", type=int, help="TCP port (default 8000; env STRIBECK_PORT)")
    serve.add_argument("--workers", type=int, help="worker processes (default 1; env STRIBECK_WORKERS)")
    serve.add_argument("--log-level", choices=("critical", "error", "warning", "info", "debug", "trace"),
                       help="uvicorn log level (default warning; env STRIBECK_LOG_LEVEL)")
    serve.add_argument("--access-log", action="store_true",
                       help="log every request at info level, on stdout (off by default; env STRIBECK_ACCESS_LOG)")
    serve.set_defaults(func=_serve)
    try:
        from .simulation_cli import register
    except ImportError:
        for name in ("simulate", "compare", "band", "plan"):
            subparsers.add_parser(name, help="(simulator not installed)").set_defaults(func=_simulation_unavailable)
    else:
        register(subparsers)
    from .sweep_cli import register as register_sweep

    register_sweep(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["sweep"]:
        # The sweep's local pool forks its workers from a fork server that imports the solver
        # stack; started before the parser imports that same stack here, the two overlap.
        from .sweep_engines import fork_server_context

        fork_server_context()
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
