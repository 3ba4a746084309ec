"""Benchmark: one J* + resolve(gpm) step of an earlier revision against the work tree, same process.

    .venv/bin/python bench/bench_revisions.py --against 7d3adae     # the project skeleton

The earlier revision's ``solvers`` package is exported with ``git archive`` into a temporary
folder and imported under another name, so both versions run interleaved in one process on the
same state (the paper's initial pose, a small twist, joints at 3 v_s) and the same load: the ratio is
what to read, the absolute numbers move with the machine's load (printed). Every piece is timed
alone, 1000 calls per round, 12 shuffled rounds; reported: min and median of the per-round medians.
The two versions' answers are compared first (they must agree to round-off).
"""

from __future__ import annotations

import argparse
import importlib
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_resolvers import interleaved_medians  # noqa: E402

from solvers.model import FreeFloatingModel  # noqa: E402
from solvers.resolvers import make_resolver, resolve  # noqa: E402
from solvers.robot import PAPER_STRIBECK_VELOCITY  # noqa: E402


def import_revision(revision: str, folder: Path):
    """``solvers`` at ``revision`` as the package ``solvers_<revision>`` (model, resolvers)."""
    archive = folder / "solvers.tar"
    with archive.open("wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", revision, "solvers"], stdout=fh, check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(folder, filter="data")
    name = f"solvers_{revision}"
    (folder / "solvers").rename(folder / name)
    sys.path.insert(0, str(folder))
    return importlib.import_module(f"{name}.model"), importlib.import_module(f"{name}.resolvers")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="7d3adae", help="git revision to compare with (default: 7d3adae)")
    args = parser.parse_args(argv)
    vs = PAPER_STRIBECK_VELOCITY
    q0 = np.deg2rad([-50.0, -170.0, 150.0, -60.0, 130.0, 170.0, 0.0])
    twist, dq_now = np.array([0.01, 0.0, 0.01, 0.0, 0.001, 0.002]), np.full(7, 3 * vs)
    with tempfile.TemporaryDirectory() as tmp:
        old_model_module, old_resolvers = import_revision(args.against, Path(tmp))
        old_model, new_model = old_model_module.FreeFloatingModel(), FreeFloatingModel()
        q_old, q_new = old_model.configuration(q0), new_model.configuration(q0)
        old_gpm, new_gpm = old_resolvers.make_resolver("gpm"), make_resolver("gpm")
        j_old, j_new = old_model.generalized_jacobian(q_old), new_model.generalized_jacobian(q_new)
        difference = np.abs(
            old_resolvers.resolve(old_gpm, j_old, twist, dq_now, vs).dq - resolve(new_gpm, j_new, twist, dq_now, vs).dq
        ).max()
        print(f"max |dq_old - dq_new| = {difference:.1e} rad/s")
        pieces = {
            f"{args.against}: J*": lambda: old_model.generalized_jacobian(q_old),
            "work tree: J*": lambda: new_model.generalized_jacobian(q_new),
            f"{args.against}: resolve(gpm)": lambda: old_resolvers.resolve(old_gpm, j_old, twist, dq_now, vs),
            "work tree: resolve(gpm)": lambda: resolve(new_gpm, j_new, twist, dq_now, vs),
            f"{args.against}: J* + resolve(gpm)": lambda: old_resolvers.resolve(
                old_gpm, old_model.generalized_jacobian(q_old), twist, dq_now, vs
            ),
            "work tree: J* + resolve(gpm)": lambda: resolve(new_gpm, new_model.generalized_jacobian(q_new), twist, dq_now, vs),
        }
        medians = interleaved_medians(pieces, rounds=12, calls=1000, warmup=300)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    print("| piece | min of round medians, us | median of round medians, us |\n| --- | ---: | ---: |")
    for name, values in medians.items():
        print(f"| {name} | {min(values):.1f} | {np.median(values):.1f} |")
    old_step = min(medians[f"{args.against}: J* + resolve(gpm)"])
    new_step = min(medians["work tree: J* + resolve(gpm)"])
    print(f"speed-up of J* + resolve(gpm): {old_step / new_step:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
