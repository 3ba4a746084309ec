"""API fuzzing: schemathesis against the OpenAPI document served by a real uvicorn on 127.0.0.1.

Every /v1 operation (and the health endpoints) gets positive and negative generated requests
(schemathesis' coverage, fuzzing and stateful phases, fixed seed). Checks, per response:

* ``not_a_server_error``: no 5xx, ever;
* ``status_code_conformance``, ``content_type_conformance``, ``response_headers_conformance``,
  ``response_schema_conformance``: every answer matches what the document declares for it;
* ``negative_data_rejection``: schema-violating input is refused with a 4xx;
* ``unsupported_method``: wrong methods get 405;
* ``finite_json_numbers`` and ``no_internals_in_errors`` (:mod:`.schemathesis_hooks`).

Left out on purpose: ``positive_data_acceptance``. Some rules cannot be written in a static
schema and are 422 by design (vector lengths depend on the chosen robot; control_period must
divide duration); the bad-input catalogue checks those answers name the field.
"""

import json
import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from tests.reliability.server import REPO

ST = Path(sys.executable).with_name("st")
CHECKS = (
    "not_a_server_error,status_code_conformance,content_type_conformance,response_headers_conformance,"
    "response_schema_conformance,negative_data_rejection,unsupported_method,"
    "finite_json_numbers,no_internals_in_errors"
)
#: Examples per operation and phase; sized so the run stays near two minutes on 2 cores.
EXAMPLES_PER_OPERATION = 25
MINIMUM_REQUESTS = 1000
SEED = 20261212
#: A crash of the fuzzer itself, not of the service: schemathesis' two threads call ast.parse
#: concurrently (hypothesis describing its strategies), which CPython 3.11 before 3.11.8 can fail
#: (CPython gh-106905; seen once in five runs). Such a run is repeated once, nothing else is.
FUZZER_CRASH = "AST constructor recursion depth mismatch"


def _interactions(report: Path) -> list[dict]:
    """(method, path, status) of every request schemathesis sent, from its NDJSON event log."""
    seen = []

    def walk(node):
        if isinstance(node, dict):
            request, response = node.get("request"), node.get("response")
            if isinstance(request, dict) and isinstance(response, dict) and "status_code" in response:
                seen.append({"method": request.get("method"), "uri": request.get("uri"), "status": response["status_code"]})
                return
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    for line in report.read_text().splitlines():
        walk(json.loads(line))
    return seen


@pytest.mark.timeout(1100)  # two bounded fuzzer runs at most (see FUZZER_CRASH)
def test_fuzzed_api_has_no_5xx_no_schema_violations_no_non_finite_numbers(bounded_server, tmp_path):
    report = tmp_path / "fuzz.ndjson"
    command = [
        str(ST), "run", f"{bounded_server.url}/openapi.json",
        "--checks", CHECKS,
        "--max-examples", str(EXAMPLES_PER_OPERATION),
        "--seed", str(SEED),
        # Two workers: with one, requests that wait (long runs, queued jobs) serialise and the run
        # passed its time bound (546 s with 12 examples, idle machine).
        "--workers", "2",
        "--request-timeout", "60",
        "--report", "ndjson", "--report-ndjson-path", str(report),
    ]
    env = {**os.environ, "SCHEMATHESIS_HOOKS": "tests.reliability.schemathesis_hooks",
           "PYTHONPATH": str(REPO), "NO_COLOR": "1"}
    completed = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=480)
    output = completed.stdout + completed.stderr
    if completed.returncode != 0 and FUZZER_CRASH in output:
        completed = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=480)
        output = completed.stdout + completed.stderr
    interactions = _interactions(report)
    statuses = Counter(i["status"] for i in interactions)
    summary = f"{len(interactions)} requests, statuses {dict(sorted(statuses.items()))}"
    print(summary)  # the figure docs/reliability.md quotes (pytest -s shows it)
    assert completed.returncode == 0, f"{summary}\n{output[-8000:]}"
    assert len(interactions) >= MINIMUM_REQUESTS, summary
    assert not [s for s in statuses if s >= 500], summary
    # Both sides were exercised: accepted requests and refused ones.
    assert statuses[200] > 0 and sum(n for s, n in statuses.items() if 400 <= s < 500) > 0, summary
    assert "Traceback" not in bounded_server.log(), bounded_server.log()[-4000:]
