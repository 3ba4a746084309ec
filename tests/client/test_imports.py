"""stribeck_client needs httpx and the wire models only: it imports, sends requests and reads
answers in a process where the solvers, the server and the numerics cannot be imported (the wire
models read the resolvers' parameter definitions, :mod:`solvers.parameters`, which import none)."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

BLOCKED = ("solvers", "service", "numpy", "pinocchio", "scipy", "fastapi", "uvicorn")
#: What of a blocked package may load: the package itself and its light parameter definitions.
ALLOWED = ("solvers", "solvers.parameters")

SCRIPT = """
import importlib.abc, json, sys

BLOCKED = BLOCKED_NAMES
ALLOWED = ALLOWED_NAMES

def blocked(name):
    allowed = any(name == a or name.startswith(a + ".parameters") or (a != "solvers" and name.startswith(a + "."))
                  for a in ALLOWED) if name.startswith("solvers") else False
    return name.split(".")[0] in BLOCKED and not allowed

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if blocked(name):
            raise ImportError(f"blocked for this test: {name}")
        return None

sys.meta_path.insert(0, Block())

import httpx
from stribeck_client import AsyncClient, Client, Retry, StribeckError
from schemas.resolve import ResolveRequest

# A wire model builds with no robot table (the server checks robots and lengths) ...
request = ResolveRequest.model_validate({"resolver": "qp", "robot": "any_arm", "q": [0.1, 0.2], "dq": [0, 0],
                                         "twist": [0.01, 0, 0, 0, 0, 0]})

# ... and a client sends it and reads the answers (no server: a mock transport): a problem as the
# one exception type, a job's status as its wire model.
def answer(http_request):
    assert http_request.headers["authorization"] == "Bearer k"
    if http_request.url.path == "/v1/resolve":
        assert json.loads(http_request.content)["robot"] == "any_arm"
        return httpx.Response(422, headers={"Content-Type": "application/problem+json"}, json={
            "type": "about:blank", "title": "Unprocessable Entity", "status": 422, "detail": "robot: unknown robot",
            "instance": "/v1/resolve", "errors": [{"field": "robot", "message": "unknown robot", "type": "value_error"}]})
    return httpx.Response(200, json={"id": "j1", "kind": "simulate", "state": "queued", "progress": 0.0,
                                     "created": 1.0, "links": {"self": "http://stribeck.invalid/v1/jobs/j1"}})

with Client("http://stribeck.invalid", api_key="k", transport=httpx.MockTransport(answer)) as client:
    try:
        client.resolve(request)
    except StribeckError as exc:
        assert exc.status == 422 and exc.fields == ["robot"], exc
    else:
        raise AssertionError("no StribeckError")
    assert client.job("j1").state == "queued"

loaded = sorted(name for name in sys.modules if blocked(name))
assert not loaded, loaded
print("ok")
""".replace("BLOCKED_NAMES", repr(BLOCKED)).replace("ALLOWED_NAMES", repr(ALLOWED))


def test_client_imports_and_works_without_solvers_server_or_numerics():
    completed = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, timeout=120,
                               env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert completed.stdout.strip() == "ok"
