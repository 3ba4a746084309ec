"""Fixtures of the reliability suite: real servers on 127.0.0.1, started and stopped by the tests."""

import pytest

from tests.reliability.server import LocalServer

#: Settings of the shared server: small simulation limits so a fuzzed or hostile run stays short.
BOUNDED = {
    "STRIBECK_MAX_SIMULATION_STEPS": "2000",
    "STRIBECK_JOB_TIMEOUT_SECONDS": "30",
    # plans of at most ~0.5 s here, so the fuzzer's valid plan requests stay within its time bound
    "STRIBECK_MAX_PLAN_EVALUATIONS": "20000",
}


@pytest.fixture(scope="session")
def bounded_server():
    with LocalServer(BOUNDED) as server:
        yield server
