"""The resolver registry: a resolver added by the recipe (its module, one register call) is on
every surface (/v1/resolve and its batch, /v1/stream, /v1/compare, the simulator, the CLI, the
OpenAPI document, readiness), and the wire models import no numerics.

Both run in a fresh interpreter: the request models are built from the registry when
:mod:`schemas.resolve` is first imported, so a new resolver is registered before that (and
``sys.modules`` shows what importing the schemas alone loads).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

TOY_OVER_HTTP = r"""
import json
import os
import numpy as np
from tests.service import toy_resolver

toy_resolver.register_toy()  # before anything builds the request models

from fastapi.testclient import TestClient
from service.app import create_app
from service.settings import Settings
from tests.service.conftest import resolve_body

out = {}
with TestClient(create_app(Settings()), raise_server_exceptions=False) as client:
    toy = client.post("/v1/resolve", json=resolve_body("null_step", null_step={"step": 0.01}))
    pinv = client.post("/v1/resolve", json=resolve_body("pinv"))
    batch = client.post("/v1/resolve/batch", json={"requests": [resolve_body("null_step"), resolve_body("pinv")]})
    bad = client.post("/v1/resolve", json=resolve_body("null_step", null_step={"step": 5.0}))
    other_block = client.post("/v1/resolve", json=resolve_body("pinv", null_step={"step": 0.1}))
    compare = client.post("/v1/compare", json={"duration": 2.0, "resolvers": [{"resolver": "null_step"}, {"resolver": "pinv"}]})
    openapi = client.get("/openapi.json").json()
    ready = client.get("/readyz")
    with client.websocket_connect("/v1/stream") as ws:
        ws.send_text(json.dumps({"resolver": "null_step", "null_step": {"step": 0.01}}))
        opened = ws.receive_json()
        ws.send_text(json.dumps({key: resolve_body()[key] for key in ("q", "dq", "twist")}))
        streamed = ws.receive_json()
    out = {
        "toy": [toy.status_code, toy.json()], "pinv": pinv.json(), "batch": [batch.status_code, batch.json()],
        "bad": [bad.status_code, bad.json()], "other_block": [other_block.status_code, other_block.json()],
        "compare": [compare.status_code, compare.json()],
        "mapping": openapi["components"]["schemas"]["ResolveRequest"]["discriminator"]["mapping"],
        "ready": [ready.status_code, ready.json()],
        "stream": [opened, streamed],
    }

# the simulator and the CLI, in process
from solvers.model import FreeFloatingModel
from solvers.parameters import make_resolver
from solvers.simulation import Scenario, simulate
import tempfile, pathlib
from service.cli import main

run = simulate(FreeFloatingModel(), Scenario(duration=2.0), make_resolver("null_step", toy_resolver.NullStepParameters(0.01)))
out["simulated"] = [run.resolver, run.summary["statuses"]]
path = pathlib.Path(tempfile.mkdtemp()) / "run.json"
out["cli"] = [main(["simulate", "--resolver", "null_step", "--param", "step=0.01", "--quiet",
                    "--json", str(path)]), json.loads(path.read_text())["resolver"] if path.exists() else None]
print(json.dumps(out))
"""

NO_NUMERICS = r"""
import importlib, json, pkgutil, sys
import schemas

names = [f"schemas.{m.name}" for m in pkgutil.iter_modules(schemas.__path__)]
for name in names:
    importlib.import_module(name)
heavy = ("solvers._native", "scipy", "pinocchio", "daqp", "osqp", "proxsuite", "qpsolvers", "solvers.resolvers")
print(json.dumps({"modules": names, "loaded": sorted(m for m in sys.modules if m.split(".")[0] in ("scipy", "pinocchio", "daqp", "osqp", "proxsuite", "qpsolvers") or m in heavy)}))
"""


def _run(script: str) -> dict:
    completed = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300,
                               env={**os.environ, "PYTHONPATH": str(REPO)})
    assert completed.returncode == 0, completed.stderr[-3000:]
    return json.loads(completed.stdout.strip().splitlines()[-1])


def test_a_resolver_added_through_the_registry_alone_is_served_over_http():
    out = _run(TOY_OVER_HTTP)
    status, toy = out["toy"]
    assert status == 200, toy
    assert toy["resolver"] == "null_step" and toy["status"] == "ok"
    assert toy["diagnostics"]["null_step"] == {"step": 0.01, "kernel_dimension": 1}
    assert toy["diagnostics"]["task_residual"] < 1e-9  # a null-space step keeps J* theta_dot = x_dot
    step = [a - b for a, b in zip(toy["dq"], out["pinv"]["dq"])]
    assert abs(sum(v * v for v in step) ** 0.5 - 0.01) < 1e-9  # |theta_dot - J^+ x_dot| = step
    status, batch = out["batch"]
    assert status == 200 and [r["resolver"] for r in batch["results"]] == ["null_step", "pinv"]
    assert batch["results"][0]["dq"] == batch["results"][1]["dq"]  # the default step is 0
    status, bad = out["bad"]
    assert status == 422 and bad["errors"][0]["field"] == "null_step.step", bad
    status, other = out["other_block"]
    assert status == 422 and other["errors"][0]["field"] == "null_step" and "resolver is 'pinv'" in other["detail"]
    status, compare = out["compare"]
    assert status == 200 and [r["label"] for r in compare["results"]] == ["null_step", "pinv"], compare
    assert set(out["mapping"]) == {"pinv", "gpm", "qp", "null_step"}
    status, ready = out["ready"]
    assert status == 200 and ready["resolvers"]["null_step"] == "ok", ready
    opened, streamed = out["stream"]
    assert opened["opened"]["resolver"] == "null_step" and opened["opened"]["parameters"] == {"step": 0.01}
    assert streamed["k"] == 0 and streamed["dq"] == toy["dq"]
    assert out["simulated"][0] == "null_step" and out["simulated"][1]["failed"] == 0
    assert out["cli"] == [0, "null_step"]


def test_importing_the_schemas_loads_no_numerics():
    out = _run(NO_NUMERICS)
    assert {"schemas.resolve", "schemas.resolvers", "schemas.simulation"} <= set(out["modules"])
    assert out["loaded"] == [], out["loaded"]
