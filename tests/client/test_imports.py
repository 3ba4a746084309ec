"""stribeck_client needs httpx and the wire models only: it imports, builds requests and reads
answers in a process where the solvers, the server and the numerics cannot be imported."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

BLOCKED = ("solvers", "service", "numpy", "pinocchio", "scipy", "fastapi", "uvicorn")

SCRIPT = f"""
import importlib.abc, sys

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {BLOCKED!r}:
            raise ImportError(f"blocked for this test: {{name}}")
        return None

sys.meta_path.insert(0, Block())

import httpx
from stribeck_client import AsyncClient, Client, Retry, StribeckError
from schemas.resolve import ResolveRequest

# A wire model builds with no robot table (the server checks robots and lengths) ...
request = ResolveRequest.model_validate({{"resolver": "qp", "robot": "any_arm", "q": [0.1, 0.2], "dq": [0, 0],
                                         "twist": [0.01, 0, 0, 0, 0, 0]}})
# ... and a client sends it and reads the answer as a wire model (no server: a mock transport).
def answer(http_request):
    assert http_request.url.path == "/v1/resolve"
    assert http_request.headers["authorization"] == "Bearer k"
    return httpx.Response(200, json={{"dq": [0.1, -0.2], "status": "ok", "resolver": "qp", "stribeck_velocity": 0.0035,
        "diagnostics": {{"task_residual": 0.0, "sigma_min": 1.0, "damping": 0.0, "min_abs_dq": 0.1,
                        "joints_below_stribeck": [], "solve_time_us": 12.0, "notes": []}}}})
with Client("http://stribeck.invalid", api_key="k", transport=httpx.MockTransport(answer)) as client:
    assert client.resolve(request).dq == [0.1, -0.2]
loaded = sorted({{name.split(".")[0] for name in sys.modules}} & set({BLOCKED!r}))
assert not loaded, loaded
print("ok")
"""


def test_client_imports_and_works_without_solvers_server_or_numerics():
    completed = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, timeout=120,
                               env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"})
    assert completed.returncode == 0, completed.stdout + completed.stderr
    assert completed.stdout.strip() == "ok"
