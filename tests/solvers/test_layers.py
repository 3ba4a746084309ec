"""The numerics stand alone: a simulation through ``solvers`` imports no web, CLI or plotting library."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
#: The application layer's libraries: HTTP (fastapi, starlette, uvicorn), terminal (rich), figures.
APPLICATION_LIBRARIES = ("fastapi", "starlette", "uvicorn", "rich", "matplotlib")

SCRIPT = """
import json, sys
from solvers.model import FreeFloatingModel
from solvers.resolvers import make_resolver
from solvers.simulation import Scenario, compare

model = FreeFloatingModel()
scenario = Scenario(duration=2.0, window=(0.5, 1.5))
results = compare(model, scenario, [make_resolver(name) for name in ("pinv", "gpm", "qp")])
loaded = sorted({name.split(".")[0] for name in sys.modules})
print(json.dumps({"steps": [len(r.series["t"]) for r in results], "modules": loaded}))
"""


def test_a_simulation_through_solvers_alone_imports_no_application_library():
    # A fresh interpreter: this test process has imported fastapi and friends already.
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=REPO, capture_output=True, text=True, check=True,
                         timeout=300)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["steps"] == [21, 21, 21]  # the run really happened: 2 s at 10 Hz, both ends
    assert "solvers" in report["modules"] and "numpy" in report["modules"]
    assert [name for name in APPLICATION_LIBRARIES if name in report["modules"]] == []
