"""service.metrics in prometheus_client's multiprocess mode, in fresh interpreters (the mode is
chosen when prometheus_client is first imported, so it cannot be switched inside this one)."""

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

PROBE = """
from service.metrics import ServiceMetrics
metrics = ServiceMetrics()
for _ in range(3):
    metrics.record_resolution("pinv", "ok", 8.0, 0)
body, _ = metrics.exposition()
print(metrics.multiprocess_dir)
print(body.decode())
"""


def _probe(cwd: Path, multiprocess_dir: str | None) -> tuple[str, str]:
    env = {key: value for key, value in os.environ.items() if key != "PROMETHEUS_MULTIPROC_DIR"}
    env["PYTHONPATH"] = str(REPO)
    if multiprocess_dir is not None:
        env["PROMETHEUS_MULTIPROC_DIR"] = multiprocess_dir
    completed = subprocess.run([sys.executable, "-c", PROBE], cwd=cwd, env=env, capture_output=True, text=True,
                               timeout=60, check=True)
    directory, _, exposition = completed.stdout.partition("\n")
    return directory, exposition


def test_multiprocess_directory_values_are_read_back(tmp_path):
    directory, exposition = _probe(tmp_path, str(tmp_path))
    assert directory == str(tmp_path)
    assert 'stribeck_resolutions_total{resolver="pinv",status="ok"} 3.0' in exposition
    assert list(tmp_path.glob("counter_*.db")), "the values were not file-backed"


def test_empty_variable_reads_the_files_prometheus_wrote_into_the_cwd(tmp_path):
    # prometheus_client treats an empty PROMETHEUS_MULTIPROC_DIR as set and writes to the cwd;
    # the exposition must find them there instead of failing every scrape.
    directory, exposition = _probe(tmp_path, "")
    assert directory == os.curdir
    assert 'stribeck_resolutions_total{resolver="pinv",status="ok"} 3.0' in exposition
    assert list(tmp_path.glob("counter_*.db"))


def test_without_the_variable_values_stay_in_memory(tmp_path):
    directory, exposition = _probe(tmp_path, None)
    assert directory == "None"
    assert 'stribeck_resolutions_total{resolver="pinv",status="ok"} 3.0' in exposition
    assert not list(tmp_path.glob("*.db"))
