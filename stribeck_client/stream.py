"""Streaming sessions over WebSocket ``/v1/stream``: :class:`Stream` and :class:`AsyncStream`.

One session is one sequence of commands, stepped on the server by the simulator's own stepping
object (so the qp's ``preview`` policy has a history):

    with Client("http://127.0.0.1:8000").stream(resolver="qp", control_period=0.001) as stream:
        answer = stream.step(q=q, dq=dq_measured, twist=twist)      # a StreamAnswer, answer.k == 0

Frames are the models of :mod:`schemas.stream`; an error frame raises :class:`StribeckError` (the
session stays open after an invalid step, not after an invalid opening frame). Needs the
``websockets`` package (``pip install 'stribeck-client[stream]'``).
"""

from __future__ import annotations

import json
from contextlib import AsyncExitStack, ExitStack
from collections.abc import Mapping, Sequence
from typing import Any

from schemas.problems import Problem
from schemas.stream import StreamAnswer, StreamOpened

from .errors import StribeckError


def stream_url(base_url: str) -> str:
    """``ws://host:port/v1/stream`` for an ``http://host:port`` server (``wss`` for ``https``)."""
    base = str(base_url).rstrip("/")
    scheme, rest = base.split("://", 1) if "://" in base else ("http", base)
    return f"{'wss' if scheme == 'https' else 'ws'}://{rest}/v1/stream"


def step_frame(q: Sequence[float], dq: Sequence[float], twist: Sequence[float], base: Mapping | None,
               window_weight: float) -> dict[str, Any]:
    frame: dict[str, Any] = {"q": list(q), "dq": list(dq), "twist": list(twist), "window_weight": window_weight}
    if base is not None:
        frame["base"] = dict(base)
    return frame


def read_answer(text: str | bytes, many: bool = False):
    """One answer frame as its model(s); an error frame raises :class:`StribeckError`."""
    frame = json.loads(text)
    if "error" in frame:
        problem = Problem.model_validate(frame["error"])
        raise StribeckError(problem.status, problem.title, problem.detail, problem.errors, problem.instance)
    if many:
        return [StreamAnswer.model_validate(entry) for entry in frame["results"]]
    return StreamAnswer.model_validate(frame)


def _websockets():
    try:
        import websockets  # noqa: F401
    except ImportError as exc:  # the stream extra is not installed
        raise StribeckError(None, "missing dependency", "Client.stream needs the 'websockets' package: "
                            "pip install 'stribeck-client[stream]'") from exc


def _denied(exc: Exception) -> StribeckError:
    """The server refused the upgrade (401 bad key, 503 too many streams): its problem details."""
    response = getattr(exc, "response", None)
    status = getattr(response, "status_code", None)
    try:
        problem = Problem.model_validate_json(response.body)
        return StribeckError(problem.status, problem.title, problem.detail, problem.errors, problem.instance)
    except (ValueError, AttributeError, TypeError):
        return StribeckError(status, "upgrade refused", str(exc))


class Stream:
    """A synchronous session (a context manager). ``opened`` is the server's ``opened`` frame."""

    def __init__(self, base_url: str, opening: Mapping[str, Any], headers: Mapping[str, str], open_timeout: float):
        _websockets()
        from websockets.exceptions import InvalidStatus
        from websockets.sync.client import connect

        self._stack = ExitStack()
        try:
            self._ws = self._stack.enter_context(connect(stream_url(base_url), additional_headers=dict(headers),
                                                         open_timeout=open_timeout, max_size=None, compression=None))
            self._ws.send(json.dumps(dict(opening)))
            self.opened = _opened(self._ws.recv())
        except InvalidStatus as exc:
            raise _denied(exc) from None
        except BaseException:
            self._stack.close()
            raise

    def step(self, q, dq, twist, *, base: Mapping | None = None, window_weight: float = 1.0) -> StreamAnswer:
        """One command: the state (``q`` rad, ``dq`` the measured joint rates rad/s, ``base``
        pose), the twist [v; omega] (inertial frame) and the window weight."""
        self._ws.send(json.dumps(step_frame(q, dq, twist, base, window_weight)))
        return read_answer(self._ws.recv())

    def steps(self, steps: Sequence[Mapping[str, Any]]) -> list[StreamAnswer]:
        """Several steps in one frame (each a dict of :meth:`step`'s fields), answered in order."""
        self._ws.send(json.dumps({"steps": [dict(step) for step in steps]}))
        return read_answer(self._ws.recv(), many=True)

    def close(self) -> None:
        self._stack.close()

    def __enter__(self) -> Stream:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsyncStream:
    """The asynchronous session: ``async with client.stream(...) as stream: await stream.step(...)``."""

    def __init__(self, base_url: str, opening: Mapping[str, Any], headers: Mapping[str, str], open_timeout: float):
        _websockets()
        self._args = (stream_url(base_url), dict(opening), dict(headers), open_timeout)
        self._ws = None
        self._stack = AsyncExitStack()
        self.opened: StreamOpened | None = None

    async def __aenter__(self) -> AsyncStream:
        from websockets.asyncio.client import connect
        from websockets.exceptions import InvalidStatus

        url, opening, headers, open_timeout = self._args
        try:
            self._ws = await self._stack.enter_async_context(connect(url, additional_headers=headers,
                                                                     open_timeout=open_timeout, max_size=None,
                                                                     compression=None))
            await self._ws.send(json.dumps(opening))
            self.opened = _opened(await self._ws.recv())
        except InvalidStatus as exc:
            raise _denied(exc) from None
        except BaseException:
            await self._stack.aclose()
            raise
        return self

    async def step(self, q, dq, twist, *, base: Mapping | None = None, window_weight: float = 1.0) -> StreamAnswer:
        """As :meth:`Stream.step`."""
        await self._ws.send(json.dumps(step_frame(q, dq, twist, base, window_weight)))
        return read_answer(await self._ws.recv())

    async def steps(self, steps: Sequence[Mapping[str, Any]]) -> list[StreamAnswer]:
        """As :meth:`Stream.steps`."""
        await self._ws.send(json.dumps({"steps": [dict(step) for step in steps]}))
        return read_answer(await self._ws.recv(), many=True)

    async def aclose(self) -> None:
        await self._stack.aclose()

    async def __aexit__(self, *exc) -> None:
        await self.aclose()


def _opened(text: str | bytes) -> StreamOpened:
    frame = json.loads(text)
    if "error" in frame:
        read_answer(text)  # raises the opening frame's error
    return StreamOpened.model_validate(frame)
