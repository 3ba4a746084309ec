"""The stribeck-client distribution (client/), as a ground station installs it: built from this
repository into a wheel, installed alone into a clean venv with its two dependencies (httpx,
pydantic), it imports and calls a real server, while numpy, scipy, Pinocchio and the service
cannot even be found there."""

import json
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from tests.client.conftest import API_KEY
from tests.conftest import PAPER_Q0

REPO = Path(__file__).resolve().parents[2]
#: Not installed with the client: what it must work without.
ABSENT = ("numpy", "scipy", "pinocchio", "solvers.resolvers", "solvers.simulation", "service", "fastapi", "uvicorn",
          "matplotlib", "pyarrow")
#: Measured 14.5 MB (docs/client.md); a bound well above it, so that a heavy dependency is caught.
MAX_INSTALLED_BYTES = 30e6


def run(*command, **options) -> subprocess.CompletedProcess:
    done = subprocess.run([str(part) for part in command], capture_output=True, text=True, timeout=300, **options)
    assert done.returncode == 0, done.stdout + done.stderr
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(the wheel, the venv's python): a venv made with ``python -m venv`` holding the client's wheel
    and what pip installs for it, at the tested versions (docker/constraints.txt pins them)."""
    root = tmp_path_factory.mktemp("stribeck-client")
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--wheel-dir", root / "wheels", REPO / "client")
    (wheel,) = (root / "wheels").glob("*.whl")
    venv = root / "venv"
    # No pip in the venv (this run's pip installs into it): its site-packages is the client's alone.
    run(sys.executable, "-m", "venv", "--without-pip", venv)
    python = venv / "bin" / "python"
    run(sys.executable, "-m", "pip", "--python", python, "install", "--no-input",
        "-c", REPO / "docker" / "constraints.txt", wheel)
    return wheel, python


def in_venv(python: Path, code: str, *args: str) -> str:
    """Run ``code`` in the venv isolated from this checkout: -I (no PYTHONPATH, no cwd on the path),
    from a directory that holds nothing importable."""
    environment = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    return run(python, "-I", "-c", code, *args, cwd=python.parents[2], env=environment).stdout


def test_the_wheel_holds_the_client_and_the_wire_models_and_depends_on_httpx_and_pydantic(installed):
    wheel, _ = installed
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        (metadata,) = [name for name in names if name.endswith(".dist-info/METADATA")]
        lines = archive.read(metadata).decode().splitlines()
    packages = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert packages == {"stribeck_client", "schemas", "solvers"}
    # of the solvers, only the parameter definitions the wire models derive from (no numerics)
    solvers = {name for name in names if name.startswith("solvers/")}
    assert solvers == {"solvers/__init__.py"} | {f"solvers/parameters/{p.name}" for p in (REPO / "solvers" / "parameters").glob("*.py")}
    assert all(name.endswith(".py") for name in names if name.split("/")[0] in packages)
    assert {Path(name).name for name in names if name.startswith("schemas/")} == {p.name for p in (REPO / "schemas").glob("*.py")}
    requires = sorted(line.split(": ", 1)[1] for line in lines if line.startswith("Requires-Dist: ") and "extra ==" not in line)
    assert [r.split(">")[0].split("=")[0].strip() for r in requires] == ["httpx", "pydantic"], requires
    with (REPO / "pyproject.toml").open("rb") as project:
        version = tomllib.load(project)["project"]["version"]
    assert f"Version: {version}" in lines and "Name: stribeck-client" in lines


CHECK = """
import importlib.util, json, sys, sysconfig
from pathlib import Path
import schemas, stribeck_client
site = Path(sysconfig.get_paths()["purelib"])
print(json.dumps({
    "from_venv": all(Path(m.__file__).is_relative_to(site) for m in (schemas, stribeck_client)),
    "found": [name for name in ABSENT if importlib.util.find_spec(name) is not None],
    "bytes": sum(p.stat().st_size for p in site.rglob("*") if p.is_file()),
}))
""".replace("ABSENT", repr(ABSENT))


def test_the_client_imports_from_its_venv_where_no_numerics_or_service_can_be_found(installed):
    _, python = installed
    report = json.loads(in_venv(python, CHECK))
    assert report["from_venv"] and report["found"] == [], report
    assert report["bytes"] < MAX_INSTALLED_BYTES, report


CALL = """
import sys
from stribeck_client import Client, StribeckError
url, key, q = sys.argv[1], sys.argv[2], [float(v) for v in sys.argv[3].split(",")]
with Client(url, api_key=key) as client:
    assert client.health()["status"] == "ok"
    answer = client.resolve(resolver="qp", q=q, dq=[0.002, -0.001, 0.0015, 0.0005, -0.002, 0.001, 0.0],
                            twist=[0.01, -0.005, 0.002, 0.001, 0.0, -0.002])
    try:
        client.resolve(resolver="pinv", q=q[:2], dq=[0.0] * 7, twist=[0.0] * 6)
    except StribeckError as exc:
        refused = (exc.status, exc.fields)
print(answer.status, len(answer.dq), answer.diagnostics.task_residual < 1e-9, refused)
"""


def test_the_installed_client_calls_a_real_server(installed, keyed_server):
    _, python = installed
    out = in_venv(python, CALL, keyed_server.url, API_KEY, ",".join(map(str, PAPER_Q0.tolist())))
    status, joints, exact, refused = out.split(" ", 3)
    assert status in ("ok", "degraded") and joints == "7" and exact == "True", out
    assert refused.strip() == "(422, ['q'])", out
