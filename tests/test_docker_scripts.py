"""The host-side scripts of the container test (docker/) import against the current code.

``make container-test`` runs them only after a container build of several minutes; an import
that a refactor broke (a name moved between modules) should fail here, in seconds, instead.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

DOCKER = Path(__file__).resolve().parents[1] / "docker"


@pytest.mark.parametrize("script", sorted(p.name for p in DOCKER.glob("*.py")))
def test_script_imports(script):
    spec = importlib.util.spec_from_file_location(f"docker_{Path(script).stem}", DOCKER / script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # module level only: the scripts run their checks from main()
    assert hasattr(module, "main")
