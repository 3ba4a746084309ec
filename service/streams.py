"""Streaming sessions (WebSocket ``/v1/stream``): one connection, one sequence of commands.

A session holds one :class:`solvers.stepping.CommandStepper`, the object the simulator steps, so
a session's commands are the simulator's for the same states, the qp's ``preview`` policy
included (its history is the session's own). An opening with ``"plan": "<plan_id>"`` (a plan of
``POST /v1/plan``, :mod:`service.plans`) makes the stepper follow that plan: step k of the session
is the plan's step k, the task corrected from the state the client sends. It lives in the memory of the worker process that
accepted the connection; nothing is shared between sessions.

Frames (:mod:`schemas.stream`): the first client frame opens the session and is answered
``{"opened": {...}}`` (the settings in use); an invalid one is answered ``{"error": ...}`` and the
connection closed with code 1008. Every later frame is one step (or ``{"steps": [...]}``), answered
by exactly one frame, in order: the ``/v1/resolve`` body plus ``k``, the step's 0-based index in
the session; an invalid step gets ``{"error": ...}`` naming the field, the session stays open and
``k`` does not advance.

Bounds, per worker: at most ``max_streams`` sessions (one more upgrade is refused with 503 +
``Retry-After``); a session with no frame for ``stream_idle_seconds`` is closed with 1001, and so
is every session when the server shuts down, after the step in flight is answered. With API keys,
each step takes one token of its key's rate limit (:mod:`service.ratelimit`); a step over the
limit is answered with a 429 problem and does not count.
"""

from __future__ import annotations

import asyncio
import dataclasses
from contextlib import contextmanager

import orjson
from pydantic import ValidationError
from starlette.websockets import WebSocket

from schemas.resolvers import client_errors
from schemas.stream import StreamOpen, StreamStep, StreamSteps
from solvers.stepping import CommandStepper

from .plans import following_resolver, stored_plan
from .problems import ServiceError, busy_problem, send_problem, service_problem, validation_problem
from .resolvers import block_of, resolver_for
from .security import API_KEY_STATE
from .translate import result_to_wire, step_command, step_settings

#: WebSocket close codes (RFC 6455): going away (idle, shutdown) and policy violation (bad opening).
GOING_AWAY, POLICY_VIOLATION = 1001, 1008


class StreamSession:
    """One session: its robot, resolver, stepper and step counter (application logic only; the
    route does the transport)."""

    def __init__(self, state, opening, api_key: int | None):
        self.state = state
        self.model = state.robots.get(opening.robot)
        time_limit = state.settings.resolve_qp_time_limit_seconds
        owner_key = None if api_key is None else state.api_key_identities[api_key]  # whose plans it may follow
        plan = stored_plan(state, opening, owner_key)
        resolver = resolver_for(opening, time_limit=time_limit) if plan is None else \
            following_resolver(opening, plan, time_limit)
        self.settings = step_settings(self.model, opening)
        self.stepper = CommandStepper(resolver, self.settings, self.model.dof, plan=plan)
        self.opening = opening
        self.following = plan is not None
        self.api_key = api_key
        self.context = {"robot": opening.robot}

    def opened(self) -> dict:
        """The ``opened`` frame: every setting the session uses (a plan's follower: the qp
        parameters with the plan's sign policy, max_acceleration and window_blend)."""
        opening = self.opening
        block = block_of(opening)
        parameters = None if block is None else block.model_dump(mode="json", by_alias=True)
        if self.following:
            parameters = dataclasses.asdict(self.stepper.resolver.parameters)
        return {"opened": {
            **opening.model_dump(mode="json", exclude={"resolver", opening.resolver}, by_alias=True),
            "resolver": opening.resolver,
            "parameters": parameters,
            "stribeck_velocity": self.settings.stribeck_velocity,
            "idle_seconds": self.state.settings.stream_idle_seconds,
        }}

    def answer(self, text: str) -> str:
        """The answer frame to one client frame (one step, or several), validated in one pass from
        its text (a step frame holds no string that could read ``"steps"``: it is a frame of steps)."""
        many = '"steps"' in text
        try:
            steps = (StreamSteps if many else StreamStep).model_validate_json(text, context=self.context)
        except ValidationError as exc:
            return _error(validation_problem(client_errors(exc.errors(include_url=False, include_input=False), False),
                                             STREAM_PATH))
        limiter = self.state.rate_limiter
        refused = None if limiter is None else limiter.refusal(self.api_key, STREAM_PATH, len(steps.steps) if many else 1)
        if refused is not None:
            return _error(refused[0])
        answer = {"results": [self._step(step) for step in steps.steps]} if many else self._step(steps)
        return orjson.dumps(answer).decode()

    def _step(self, step: StreamStep) -> dict:
        k = self.stepper.steps
        result = step_command(self.stepper, self.model, step)
        d = result.diagnostics
        self.state.metrics.record_resolution(result.resolver, str(result.status), d.solve_time_us,
                                             len(getattr(result.details, "fallbacks", ()) or ()))
        answer = result_to_wire(result, self.settings.stribeck_velocity)
        answer["k"] = k
        return answer


#: The route's path, the ``instance`` of every problem a session reports.
STREAM_PATH = "/v1/stream"


def _error(problem: dict) -> str:
    return orjson.dumps({"error": problem}).decode()


class StreamHub:
    """The sessions of this worker: their count against ``max_streams``, and their shutdown."""

    def __init__(self, max_streams: int, idle_seconds: float, retry_after_seconds: int):
        self.max_streams = max_streams
        self.idle_seconds = idle_seconds
        self.retry_after_seconds = retry_after_seconds
        self.open = 0

    def refusal(self) -> tuple[dict, dict] | None:
        """The 503 problem and headers for one more session, or None when there is room."""
        if self.open < self.max_streams:
            return None
        return busy_problem("streams", f"{self.max_streams} streams open", STREAM_PATH, self.retry_after_seconds)

    @contextmanager
    def held(self):
        self.open += 1
        try:
            yield
        finally:
            self.open -= 1


async def serve_stream(websocket: WebSocket, connection) -> None:
    """The whole life of one ``/v1/stream`` connection (``connection``: its
    :class:`service.connections.GuardedConnection`, or None under a test client)."""
    state = websocket.app.state
    hub: StreamHub = state.streams
    refused = hub.refusal()
    if refused is not None:
        state.metrics.count_refused("streams")
        await send_problem(websocket.scope, websocket.receive, websocket.send, *refused)
        return
    with hub.held():
        await websocket.accept()
        link = _Link(websocket, hub.idle_seconds)
        if connection is not None:
            connection.on_shutdown = link.shut_down
        session = await _open(link, state)
        while session is not None:
            text = await link.next_frame()
            if text is None:
                return
            await websocket.send_text(session.answer(text))


async def _open(link: "_Link", state) -> StreamSession | None:
    """The session of the opening frame, after answering it; None when the connection ended."""
    text = await link.next_frame()
    if text is None:
        return None
    api_key = link.websocket.scope.get("state", {}).get(API_KEY_STATE)
    try:
        session = StreamSession(state, StreamOpen.model_validate_json(text).root, api_key)
    except ValidationError as exc:
        problem = validation_problem(client_errors(exc.errors(include_url=False, include_input=False), True), STREAM_PATH)
    except ServiceError as exc:
        problem = service_problem(exc, STREAM_PATH)
    else:
        await link.websocket.send_text(orjson.dumps(session.opened()).decode())
        return session
    await link.websocket.send_text(_error(problem))
    await link.websocket.close(POLICY_VIOLATION)
    return None


class _Link:
    """The transport side of a session: the next frame, within the idle time, until shutdown."""

    def __init__(self, websocket: WebSocket, idle_seconds: float):
        self.websocket = websocket
        self.idle_seconds = idle_seconds
        self.task = asyncio.current_task()
        self.closing = False
        self.waiting = False

    def shut_down(self) -> None:
        """The server is shutting down: close with 1001 once the step in flight is answered (a
        session waiting for its next frame has none: it closes now)."""
        self.closing = True
        if self.waiting:
            self.task.cancel()

    async def next_frame(self) -> str | None:
        """The next frame's text; None after closing with 1001 (idle, or shutdown) or when the
        client left."""
        if self.closing:
            return await self._going_away()
        self.waiting = True
        try:
            async with asyncio.timeout(self.idle_seconds):
                message = await self.websocket.receive()
        except TimeoutError:
            return await self._going_away()
        except asyncio.CancelledError:
            if not self.closing:
                raise
            self.task.uncancel()
            return await self._going_away()
        finally:
            self.waiting = False
        if message["type"] == "websocket.disconnect":
            return None
        text = message.get("text")
        # a binary frame is answered as JSON too (its bytes decoded as UTF-8)
        return text if text is not None else message.get("bytes", b"").decode("utf-8", "replace")

    async def _going_away(self) -> None:
        await self.websocket.close(GOING_AWAY)
        return None
