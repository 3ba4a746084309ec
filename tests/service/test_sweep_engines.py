"""The local and Ray engines run the same rows, run for run (a local Ray with 2 CPUs)."""

import pytest

from schemas.sweeps import SweepSpec
from service.robots import RobotRegistry
from service.sweep_engines import LocalEngine, RayEngine, batches
from service.sweeps import plan_for

TIMINGS = ("wall_time_s", "solve_time_us")


def motion(results):
    """Results by run index, without the entries that time the machine."""
    out = {}
    for r in results:
        assert r["run_index"] not in out  # each run once
        out[r["run_index"]] = {**r, "summary": {k: v for k, v in r["summary"].items() if k not in TIMINGS}}
    return out


@pytest.fixture(scope="module")
def plan():
    spec = SweepSpec.model_validate({
        "variants": [{"resolver": "pinv"}, {"resolver": "gpm"}, {"resolver": "qp"}],
        "scenario": {"duration": 2.0, "control_period": 0.1},
        "grid": {"stribeck_velocity": [0.0035, 0.01]},
        "random": {"count": 2, "seed": 9, "goal_offset": 0.25},
    })
    return plan_for(spec, RobotRegistry("paper_arm").get)


def test_batches_cover_every_index_once():
    assert batches([4, 5, 6, 7, 8], 2) == [[4, 5], [6, 7], [8]]


@pytest.mark.timeout(400)
def test_local_and_ray_engines_give_identical_rows(plan):
    pytest.importorskip("ray", reason="the ray extra is installed by make test")
    import ray

    indices = list(range(plan.runs_total))
    local = [r for batch in LocalEngine(2).run(plan, indices, batch_size=2) for r in batch]
    try:
        remote = [r for batch in RayEngine(2).run(plan, indices, batch_size=3) for r in batch]
    finally:
        if ray.is_initialized():
            ray.shutdown()
    assert not ray.is_initialized()  # the engine shut down the instance it started
    assert len(local) == len(remote) == plan.runs_total == 12
    assert motion(local) == motion(remote)
    assert all(r["error"] is None for r in local)
