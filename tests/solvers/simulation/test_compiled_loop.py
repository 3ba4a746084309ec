"""The compiled control loop against its reference, the Python loop (solvers/simulation/compiled.py).

A run through ``solvers._kinematics.KinematicLoop`` must give the series of the same run through
the Python loop (``simulate(..., compiled=False)``), whose every step is the Python
``CommandStepper.step``: the loop commands what the stepper of ``/v1/resolve`` and of a stream
would. (One step of each, compiled against Python: tests/solvers/test_command_step.py.)
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solvers.parameters.fields import build
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.simulation import Scenario, simulate
from solvers.stepping import CommandStepper
from tests.conftest import VS

#: Series that are not functions of the run (the resolvers' own timers).
TIMERS = ("solve_time_us",)

RESOLVERS = {
    "qp default (interval)": ("qp", None),
    "qp keep signs": ("qp", {"sign_policy": "keep"}),
    "qp no slew bound": ("qp", {"max_acceleration": None}),
    "pinv": ("pinv", None),
}


def _resolver(name: str, fields):
    return make_resolver(name) if fields is None else make_resolver(name, build(QpParameters, fields))


def _counted_steps(monkeypatch) -> list[int]:
    """Count the Python stepper's steps (the samples the compiled loop left to Python)."""
    calls = []
    original = CommandStepper.step

    def counted(self, *args, **kwargs):
        calls.append(self.steps)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(CommandStepper, "step", counted)
    return calls


def _assert_same_series(compiled, reference):
    assert compiled.series.keys() == reference.series.keys()
    for name, values in reference.series.items():
        if name in TIMERS:
            continue
        other = compiled.series[name]
        assert other.dtype == values.dtype and other.shape == values.shape, name
        np.testing.assert_array_equal(other, values, err_msg=name)  # bit for bit (NaN equals NaN)
    summary = {k: v for k, v in compiled.summary.items() if "time" not in k}
    assert summary == {k: v for k, v in reference.summary.items() if "time" not in k}


@pytest.mark.parametrize("label", RESOLVERS)
@pytest.mark.parametrize("scenario", [
    Scenario(control_period=0.1),
    Scenario(control_period=0.05, window_blend=1.0, duration=20.0, window=(4.0, 16.0)),  # blends every step of a ramp
], ids=["paper at 10 Hz", "ramped window"])
def test_compiled_loop_gives_the_python_loops_series(paper_model, monkeypatch, label, scenario):
    name, fields = RESOLVERS[label]
    reference = simulate(paper_model, scenario, _resolver(name, fields), compiled=False)
    python_steps = _counted_steps(monkeypatch)
    compiled = simulate(paper_model, scenario, _resolver(name, fields))
    assert len(python_steps) < 0.05 * (scenario.steps + 1)  # the compiled loop took (nearly) every sample
    _assert_same_series(compiled, reference)


@pytest.mark.parametrize("name", ["qp", "pinv"])
def test_compiled_loop_within_tight_limits(paper_model, monkeypatch, name):
    """Tightened speed limits make the box bind: the safety layer scales and the qp holds joints at
    bounds (limited joints, limit scales, degraded statuses), in both loops alike."""
    limits = paper_model.limits.tightened({"velocity": [0.08] * 7})
    scenario = Scenario(control_period=0.1)
    reference = simulate(paper_model, scenario, make_resolver(name), limits=limits, compiled=False)
    assert reference.series["limited"].any()
    assert (reference.series["limit_scale"] < 1.0).any() or name == "qp"  # the qp holds joints at bounds instead
    python_steps = _counted_steps(monkeypatch)
    compiled = simulate(paper_model, scenario, make_resolver(name), limits=limits)
    assert not python_steps
    _assert_same_series(compiled, reference)


def test_steps_the_compiled_lanes_do_not_answer_are_taken_in_python(paper_model, monkeypatch):
    """At 0.02 rad/s the paper's twist is out of reach inside the window: the qp's general path
    scales it (twist_scaled), which the compiled step leaves to the Python stepper, sample by
    sample, and the run goes on in the compiled loop."""
    limits = paper_model.limits.tightened({"velocity": [0.02] * 7})
    scenario = Scenario(control_period=0.1)
    reference = simulate(paper_model, scenario, make_resolver("qp"), limits=limits, compiled=False)
    python_steps = _counted_steps(monkeypatch)
    compiled = simulate(paper_model, scenario, make_resolver("qp"), limits=limits)
    assert 0 < len(python_steps) < scenario.steps + 1 - 50  # both loops took samples
    _assert_same_series(compiled, reference)


class _HandingOver:
    """A compiled loop that hands every ``every``-th sample to Python, as it does a sample its
    step does not cover: the hand-over itself, exercised on every kind of step."""

    def __init__(self, loop, every: int):
        self.loop, self.every = loop, every

    def record_into(self, *arrays):
        self.loop.record_into(*arrays)

    def run(self, q_full, command, start, stop):
        if start % self.every == 0:
            return start, q_full, command
        return self.loop.run(q_full, command, start, min(stop, (start // self.every + 1) * self.every))


def test_samples_handed_to_python_continue_the_same_run(paper_model, monkeypatch):
    from solvers.simulation import runner

    scenario = Scenario(control_period=0.05, window_blend=1.0)
    reference = simulate(paper_model, scenario, make_resolver("qp"), compiled=False)
    original = runner.compiled_loop
    monkeypatch.setattr(runner, "compiled_loop", lambda *args: _HandingOver(original(*args), 7))
    python_steps = _counted_steps(monkeypatch)
    compiled = simulate(paper_model, scenario, make_resolver("qp"))
    assert len(python_steps) == len(range(0, scenario.steps + 1, 7))
    _assert_same_series(compiled, reference)


@pytest.mark.parametrize("scenario", [
    Scenario(control_period=0.1, task="position"),
    Scenario(control_period=0.1, plant="servo"),
    Scenario(control_period=0.1, stribeck_velocity=(VS,) * 7),
], ids=["position task", "servo plant", "per-joint v_s"])
def test_runs_outside_the_compiled_loop_take_every_step_in_python(paper_model, monkeypatch, scenario):
    python_steps = _counted_steps(monkeypatch)
    simulate(paper_model, dataclasses.replace(scenario, duration=4.0, window=(1.0, 3.0)), make_resolver("qp"))
    assert len(python_steps) == 41
