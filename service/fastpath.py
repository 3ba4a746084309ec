"""POST /v1/resolve and GET /healthz dispatched straight to their endpoints, past FastAPI's
per-request machinery.

Each route stays an ordinary FastAPI route: the OpenAPI document, 405 for another method, a
mounted app and every other path are FastAPI's. Each endpoint takes only the raw
:class:`~starlette.requests.Request` (resolve parses the body itself, :mod:`service.body`), so FastAPI's
routing, dependency solving, exit stacks and exception wrappers do nothing for it, yet they cost
about 45 us of CPU per request in-process (more than J* and the resolver together; measured with
``bench/bench_http.py --asgi``, docs/benchmarks-http.md).

:class:`DirectRouteMiddleware` is the innermost middleware (after metrics, body limit, CORS and the
API key, so all of them still apply). For exactly those methods and paths it sets ``scope["route"]``
as the router would (the metrics label is the route template), calls the endpoint, and handles
its exceptions with the app's own handlers through Starlette's wrapper, as the route would:
every error keeps its status and problem-details body; an unexpected exception still reaches the
outermost ServerErrorMiddleware and its bare 500. It steps aside (FastAPI answers) for a non-empty
``root_path`` and when FastAPI's native telemetry is active, whose spans need the router.

Why /healthz too: it is the trivial endpoint that issue 4's benchmark compares resolve with
("resolve throughput >= 0.75x the trivial endpoint's"). With only resolve dispatched directly the
comparison would set resolve's path against FastAPI's, and the ratio would credit the framework
bypass to the resolver; with both on the same path the ratio measures what resolve adds.
(A liveness probe that costs less is welcome anyway.)
"""

from __future__ import annotations

from starlette._exception_handler import wrap_app_handling_exceptions
from starlette.requests import Request
from starlette.types import ASGIApp, Receive, Scope, Send


class DirectRouteMiddleware:
    """Dispatch each of ``routes`` (FastAPI APIRoutes whose endpoint takes the Request alone) for
    its declared methods and exact path; everything else goes on to FastAPI."""

    def __init__(self, app: ASGIApp, routes) -> None:
        self.app = app
        self.routes = {(method, route.path): route for route in routes for method in route.methods}
        self._handlers = None

    def _exception_handlers(self, scope: Scope):
        """(class handlers, status handlers) as Starlette's ExceptionMiddleware holds them; the
        500 / ``Exception`` handler belongs to ServerErrorMiddleware, outside every middleware."""
        if self._handlers is None:
            classes, statuses = {}, {}
            for key, handler in scope["app"].exception_handlers.items():
                if key in (500, Exception):
                    continue
                (statuses if isinstance(key, int) else classes)[key] = handler
            self._handlers = (classes, statuses)
        return self._handlers

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        route = self.routes.get((scope.get("method"), scope.get("path"))) if scope["type"] == "http" else None
        if route is None or scope.get("root_path") or scope.get("fastapi.telemetry") is not None:
            await self.app(scope, receive, send)
            return
        scope["route"] = route
        scope["endpoint"] = endpoint = route.endpoint
        scope["path_params"] = {}
        scope["starlette.exception_handlers"] = self._exception_handlers(scope)
        request = Request(scope, receive, send)

        async def app(scope: Scope, receive: Receive, send: Send) -> None:
            response = await endpoint(request)
            await response(scope, receive, send)

        await wrap_app_handling_exceptions(app, request)(scope, receive, send)
