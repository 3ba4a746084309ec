"""The compiled control loop against its reference, the Python loop (solvers/simulation/compiled.py).

A run through ``solvers._kinematics.KinematicLoop`` must give the series of the same run through
the Python loop (``simulate(..., compiled=False)``), whose every step is ``CommandStepper.step``:
the loop commands what the stepper of ``/v1/resolve`` and of a stream would. One compiled step
(``_native.command_step``) is compared with ``CommandStepper.step`` on random states, and where it
declines the Python stepper's answer must be one the compiled lanes do not give.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solvers import _native
from solvers.parameters.fields import build
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.resolvers.qp import backends
from solvers.simulation import Scenario, simulate
from solvers.simulation.compiled import step_config
from solvers.simulation.runner import STATUS_CODES
from solvers.stepping import CommandStepper, StepSettings
from tests.conftest import VS, random_arm_state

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
        if values.dtype.kind == "f":
            np.testing.assert_allclose(other, values, rtol=0.0, atol=1e-12, err_msg=name)
        else:
            assert np.array_equal(other, values), name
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


@pytest.mark.parametrize("fields", [None, {"sign_policy": "keep"}, {"max_acceleration": None}, "pinv"])
@pytest.mark.parametrize("weight", [1.0, 0.35, 0.0])
def test_one_compiled_step_is_the_python_stepper_step(paper_model, rng, fields, weight):
    resolver = make_resolver("pinv") if fields == "pinv" else _resolver("qp", fields)
    period, gain = 0.01, 0.5
    tight = paper_model.limits.tightened({"velocity": [0.02] * 7})
    compared = declined = 0
    for limits in (paper_model.limits, tight):
        config = step_config(resolver, VS, period, gain)
        for _ in range(150):
            jac, twist, dq_now = random_arm_state(rng, speed=rng.choice([1.0, 10.0]))
            q = rng.uniform(limits.position_lower, limits.position_upper) if np.all(
                np.isfinite(limits.position_lower)) else rng.uniform(-3.0, 3.0, 7)
            stepper = CommandStepper(resolver, StepSettings(VS, limits, period, gain), 7, history=False)
            expected = stepper.step(jac, twist, q, dq_now, weight)
            found = _native.command_step(config, jac, twist, q, limits.kinematic_rows, dq_now, weight)
            if found is None:
                declined += 1
                # declined only where the compiled lanes do not answer: the general path (another
                # backend, or the twist scaled into the limits first), a damped J*
                codes = {note.code for note in expected.diagnostics.notes}
                assert expected.details is None or expected.details.backend != "nullspace" or \
                    expected.diagnostics.damping > 0.0 or "twist_scaled" in codes, expected
                continue
            compared += 1
            dq, status, residual, min_abs, below, limited, limit_scale, solve_us = found
            np.testing.assert_allclose(dq, expected.dq, rtol=0.0, atol=1e-13)
            assert status == STATUS_CODES[expected.status]
            diagnostics = expected.diagnostics
            assert residual == pytest.approx(diagnostics.task_residual, rel=1e-9, abs=1e-15)
            assert min_abs == pytest.approx(diagnostics.min_abs_dq, rel=1e-12, abs=1e-15)
            assert below == diagnostics.joints_below_stribeck
            assert limited == diagnostics.limited_joints and limit_scale == pytest.approx(diagnostics.limit_scale)
            assert solve_us > 0.0
    assert compared > 0.5 * (compared + declined)  # the tight box scales many random twists (declined)


def test_configurations_the_compiled_step_leaves_to_python(paper_model, monkeypatch):
    assert step_config(make_resolver("gpm"), VS, 0.01, 0.5) is None
    for fields in ({"sign_policy": "preview"}, {"task_tolerance": 1e-3}, {"time_limit_s": 0.01},
                   {"backend": "daqp"}):
        assert step_config(_resolver("qp", fields), VS, 0.01, 0.5) is None, fields
    assert step_config(make_resolver("qp"), (VS,) * 7, 0.01, 0.5) is None  # one v_s per joint
    monkeypatch.setitem(backends.BACKENDS, "nullspace", backends.BACKENDS["daqp"])  # fault injection
    assert step_config(make_resolver("qp"), VS, 0.01, 0.5) is None


@pytest.mark.parametrize("scenario", [
    Scenario(control_period=0.1, task="position"),
    Scenario(control_period=0.1, plant="servo"),
    Scenario(control_period=0.1, stribeck_velocity=(VS,) * 7),
], ids=["position task", "servo plant", "per-joint v_s"])
def test_runs_outside_the_compiled_loop_take_every_step_in_python(paper_model, monkeypatch, scenario):
    python_steps = _counted_steps(monkeypatch)
    simulate(paper_model, dataclasses.replace(scenario, duration=4.0, window=(1.0, 3.0)), make_resolver("qp"))
    assert len(python_steps) == 41
