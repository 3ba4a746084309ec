"""Start-up cost: the container's cold-start target (<= 2 s to healthy) depends on what importing
the app pulls in. matplotlib alone is ~0.4 s of CPU and is needed only for PNG answers."""

import subprocess
import sys


def test_importing_the_app_does_not_import_matplotlib():
    code = "import sys, service.app; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip() == "False"
