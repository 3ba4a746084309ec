"""Where the CPU time of one POST /v1/resolve goes, in-process, against the same run's references.

Two tables, both CPU time (``time.process_time``), steadier than wall time on a shared machine:

* **requests** through the whole ASGI app (every middleware, FastAPI's routing, the route), cases
  interleaved over ``--rounds`` rounds of ``--calls`` calls, median of the rounds:
  GET /healthz (the trivial route); a POST that only reads its body, and one that only parses it
  (``service.body.parse_body``), both added in front of the app's routes for this measurement;
  POST /v1/resolve with pinv and with the default qp. The differences between rows are the costs
  of the body's transport through the middleware, of validation, and of the route's own work.
* **pieces** of the route's work, each called alone (best of 5 x ``--calls``): validation, the
  duplicate-key check, the resolver and stepper set-up, the configuration, J*, the step, the
  wire dict, orjson, the metrics.

    .venv/bin/python bench/http_breakdown.py [--calls 1500] [--rounds 7]

No sockets: what uvicorn and the kernel add per request is in ``bench/bench_http.py``.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np
import orjson

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_http import asgi_call, resolve_body  # noqa: E402
from fastapi import Request  # noqa: E402
from fastapi.routing import APIRoute  # noqa: E402
from starlette.responses import Response  # noqa: E402

from schemas.resolve import ResolveRequest  # noqa: E402
from service import translate  # noqa: E402
from service.app import create_app  # noqa: E402
from service.body import duplicate_key, parse_body  # noqa: E402
from solvers.stepping import CommandStepper  # noqa: E402


async def _body_only(request: Request) -> Response:
    await request.body()
    return Response(b"{}", media_type="application/json")


async def _parse_only(request: Request) -> Response:
    await parse_body(request, ResolveRequest)
    return Response(b"{}", media_type="application/json")


def measured_app():
    """The service's app with the two reference routes first in its route list (a route's place
    in the list is part of its matching cost)."""
    app = create_app()
    for path, endpoint in (("/v1/_parse_only", _parse_only), ("/v1/_body_only", _body_only)):
        app.router.routes.insert(0, APIRoute(path, endpoint, methods=["POST"]))
    return app


def request_costs(calls: int, rounds: int) -> dict[str, float]:
    app = measured_app()
    pinv, qp = resolve_body("pinv").encode(), resolve_body("qp").encode()
    cases = {
        "GET /healthz (trivial)": ("GET", "/healthz", b""),
        "POST, body read only": ("POST", "/v1/_body_only", qp),
        "POST, body parsed only (parse_body)": ("POST", "/v1/_parse_only", qp),
        "POST /v1/resolve pinv": ("POST", "/v1/resolve", pinv),
        "POST /v1/resolve qp": ("POST", "/v1/resolve", qp),
    }

    async def measure() -> dict[str, list[float]]:
        samples: dict[str, list[float]] = {name: [] for name in cases}
        async with app.router.lifespan_context(app):
            for _ in range(rounds):
                for name, (method, path, body) in cases.items():
                    for _ in range(100):
                        await asgi_call(app, method, path, body)
                    started = time.process_time()
                    for _ in range(calls):
                        await asgi_call(app, method, path, body)
                    samples[name].append((time.process_time() - started) / calls * 1e6)
        return samples

    return {name: statistics.median(values) for name, values in asyncio.run(measure()).items()}


def piece_costs(calls: int) -> dict[str, float]:
    app = create_app()
    state = app.state
    raw = resolve_body("qp").encode()
    body = ResolveRequest.model_validate_json(raw).root
    model = state.robots.get(body.robot)
    limit = state.settings.resolve_qp_time_limit_seconds
    resolver = translate.resolver_for(body, "", limit)
    settings = translate.step_settings(model, body)
    stepper = CommandStepper(resolver, settings, model.dof, history=False)
    q_full = translate.configuration(model, body.q, body.base)
    jacobian = model.generalized_jacobian(q_full)
    twist, dq = np.asarray(body.twist), np.asarray(body.dq)
    result = translate.run_resolve(model, body, "", limit)
    wire = translate.result_to_wire(result, 0.0035)
    pieces = {
        "validation (model_validate_json)": lambda: ResolveRequest.model_validate_json(raw),
        "duplicate-key check": lambda: duplicate_key(raw),
        "resolver + step settings + stepper": lambda: CommandStepper(translate.resolver_for(body, "", limit),
                                                                     translate.step_settings(model, body),
                                                                     model.dof, history=False),
        "configuration": lambda: translate.configuration(model, body.q, body.base),
        "J*": lambda: model.generalized_jacobian(q_full),
        "qp step (stepper.step)": lambda: stepper.step(jacobian, twist, body.q, dq, 1.0),
        "wire dict (result_to_wire)": lambda: translate.result_to_wire(result, 0.0035),
        "orjson.dumps": lambda: orjson.dumps(wire),
        "metrics (record_resolution)": lambda: state.metrics.record_resolution(result.resolver, str(result.status),
                                                                               1.0, 0),
    }
    costs = {}
    for name, piece in pieces.items():
        piece()
        costs[name] = min(timeit.repeat(piece, timer=time.process_time, number=calls, repeat=5)) / calls * 1e6
    return costs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=1500)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)
    load = os.getloadavg()[0]
    requests = request_costs(args.calls, args.rounds)
    pieces = piece_costs(args.calls)
    trivial = requests["GET /healthz (trivial)"]
    print(f"# CPU us per request, in-process ASGI (median of {args.rounds} rounds x {args.calls}); "
          f"load average {load:.2f} on {os.cpu_count()} CPUs")
    print("| request | CPU us | above /healthz |\n|---|---:|---:|")
    for name, value in requests.items():
        print(f"| {name} | {value:.0f} | {value - trivial:+.0f} |")
    print(f"\n# pieces of the qp route, CPU us per call (best of 5 x {args.calls})")
    print("| piece | CPU us |\n|---|---:|")
    for name, value in pieces.items():
        print(f"| {name} | {value:.1f} |")
    print(f"| sum of the pieces | {sum(pieces.values()):.1f} |")
    step = pieces["J*"] + pieces["qp step (stepper.step)"]
    target = trivial + 3 * step
    print(f"\ntarget /v1/resolve qp <= /healthz + 3 x (J* + qp step) = {trivial:.0f} + 3 x {step:.0f} = {target:.0f} us "
          f"(CPU, in-process): {requests['POST /v1/resolve qp']:.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
