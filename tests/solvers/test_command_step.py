"""The compiled command step against its reference, the Python step (solvers/command_step.py).

``CommandStepper.step`` answers from ``_native.command_step`` where it covers the resolver and the
state, and from the Python step (``CommandStepper(..., compiled=False)``) everywhere else; both
must give the same :class:`ResolveResult`: command, status, diagnostics, notes (their texts) and
details, only the timer differs. Where the compiled step declines, the Python answer must be one
its lanes do not give.
"""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

from solvers.command_step import command_step, step_config
from solvers.parameters.fields import build
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import QpParameters
from solvers.stepping import CommandStepper, StepSettings
from tests.conftest import VS, random_arm_state

PERIOD, GAIN = 0.01, 0.5
RESOLVERS = {
    "qp": lambda: make_resolver("qp"),
    "qp keep": lambda: make_resolver("qp", build(QpParameters, {"sign_policy": "keep"})),
    "qp no slew": lambda: make_resolver("qp", build(QpParameters, {"max_acceleration": None})),
    "qp server time limit": lambda: make_resolver("qp", build(QpParameters, {"time_limit_s": 0.02})),
    "pinv": lambda: make_resolver("pinv"),
}


def assert_same_answer(compiled, python):
    assert compiled.resolver == python.resolver
    assert compiled.status == python.status
    np.testing.assert_array_equal(compiled.dq, python.dq)
    # assert_equal: NaN equals NaN (the objective of a non-finite task's answer)
    np.testing.assert_equal(asdict(replace(compiled.diagnostics, solve_time_us=0.0)),
                            asdict(replace(python.diagnostics, solve_time_us=0.0)))
    assert type(compiled.details) is type(python.details)
    if python.details is not None:
        np.testing.assert_equal(asdict(compiled.details), asdict(python.details))


def _steppers(resolver, limits):
    settings = StepSettings(VS, limits, PERIOD, GAIN)
    return (CommandStepper(resolver, settings, 7, history=False),
            CommandStepper(resolver, settings, 7, history=False, compiled=False))


def _joint_angles(rng, limits):
    return rng.uniform(limits.position_lower, limits.position_upper)


@pytest.mark.parametrize("label", RESOLVERS)
@pytest.mark.parametrize("weight", [1.0, 0.35, 0.0])
def test_the_compiled_step_gives_the_python_steps_answer(paper_model, rng, label, weight):
    resolver = RESOLVERS[label]()
    tight = paper_model.limits.tightened({"velocity": [0.02] * 7})
    answered = declined = 0
    noted = set()
    for limits in (paper_model.limits, tight):
        compiled, python = _steppers(resolver, limits)
        assert compiled.compiled_config is not None and python.compiled_config is None
        for _ in range(120):
            jac, twist, dq_now = random_arm_state(rng, speed=rng.choice([1.0, 10.0]))
            q = _joint_angles(rng, limits)
            expected = python.step(jac, twist, q, dq_now, weight)
            assert_same_answer(compiled.step(jac, twist, q, dq_now, weight), expected)
            found = command_step(compiled.compiled_config, resolver, compiled.settings, jac, twist, q, dq_now, weight)
            if found is None:
                declined += 1
                # only where the compiled lanes do not answer: the general path (another backend,
                # or the twist scaled into the limits first), a damped J*
                codes = {note.code for note in expected.diagnostics.notes}
                assert expected.details is None or expected.details.backend != "nullspace" or \
                    expected.diagnostics.damping > 0.0 or "twist_scaled" in codes, expected
                continue
            answered += 1
            noted.update(note.code for note in found.diagnostics.notes)
            assert_same_answer(found, expected)
            assert found.diagnostics.solve_time_us > 0.0
    assert answered > 0.5 * (answered + declined)  # the tight box scales many random twists (declined)
    if weight < 1.0 or label == "pinv":
        assert any(code.startswith("joint_limit") for code in noted), noted  # the safety layer's notes compared


@pytest.mark.parametrize("label", RESOLVERS)
def test_malformed_and_unsafe_steps_answer_as_the_python_step(paper_model, rng, label):
    """Non-finite input, an overflowing residual, a state outside the position limits, wrong
    shapes: the compiled step's answer (or its refusal, then the Python one) is the Python step's."""
    resolver = RESOLVERS[label]()
    limits = paper_model.limits
    jac, twist, dq_now = random_arm_state(rng)
    q = _joint_angles(rng, limits)
    outside = q.copy()
    outside[2] = limits.position_upper[2] + 0.1
    cases = [
        (jac, np.full(6, np.nan), q, dq_now),
        (jac, twist * 1e305, q, dq_now),
        (jac, twist, q, np.full(7, np.nan)),
        (np.full((6, 7), np.inf), twist, q, dq_now),
        (jac, twist, outside, dq_now),
        (jac[:5], twist, q, dq_now),
        (jac, twist[:5], q, dq_now),
        (jac, twist, q, dq_now[:6]),
        (np.zeros((0, 7)), np.zeros(0), q, dq_now),
        (np.where(np.arange(42).reshape(6, 7) == 9, np.nan, jac), twist, q, dq_now),
    ]
    for weight in (1.0, 0.5, 0.0, np.nan):
        for case in cases:
            compiled, python = _steppers(resolver, limits)
            assert_same_answer(compiled.step(*case, weight), python.step(*case, weight))


def test_a_lane_answer_later_than_the_time_limit_is_left_to_the_python_step(paper_model, rng):
    resolver = make_resolver("qp", build(QpParameters, {"time_limit_s": 1e-9}))
    compiled, _ = _steppers(resolver, paper_model.limits)
    jac, twist, dq_now = random_arm_state(rng)
    q = _joint_angles(rng, paper_model.limits)
    assert command_step(compiled.compiled_config, resolver, compiled.settings, jac, twist, q, dq_now, 1.0) is None
    answer = compiled.step(jac, twist, q, dq_now, 1.0)
    assert answer.details.fallbacks and answer.details.fallbacks[0].backend == "nullspace"  # late, in Python too


def test_a_bound_or_backend_changed_after_the_stepper_was_made_is_honoured(paper_model, rng, monkeypatch):
    from solvers.resolvers.qp import backends, constraints

    resolver = make_resolver("qp")
    compiled, python = _steppers(resolver, paper_model.limits)
    jac, twist, dq_now = random_arm_state(rng)
    q = _joint_angles(rng, paper_model.limits)

    def capped(task, parameters):  # |theta_dot_3| <= 1e-3 rad/s
        lower, upper = np.full(7, -np.inf), np.full(7, np.inf)
        lower[3], upper[3] = -1e-3, 1e-3
        return lower, upper

    monkeypatch.setattr(constraints, "VELOCITY_BOUNDS", [constraints.joint_limit_box, capped])
    assert command_step(compiled.compiled_config, resolver, compiled.settings, jac, twist, q, dq_now, 1.0) is None
    assert_same_answer(compiled.step(jac, twist, q, dq_now, 1.0), python.step(jac, twist, q, dq_now, 1.0))
    monkeypatch.undo()
    monkeypatch.setitem(backends.BACKENDS, "nullspace", backends.BACKENDS["daqp"])  # fault injection
    assert command_step(compiled.compiled_config, resolver, compiled.settings, jac, twist, q, dq_now, 1.0) is None


def test_configurations_without_a_compiled_step(paper_model, monkeypatch):
    from solvers.resolvers.qp import backends

    assert step_config(make_resolver("gpm"), VS, PERIOD, GAIN) is None
    for vs in (0.0, -VS, np.nan, np.inf):  # the Python step refuses these
        assert step_config(make_resolver("qp"), float(vs), PERIOD, GAIN) is None
    for period, gain in ((0.0, GAIN), (np.inf, GAIN), (PERIOD, 0.0), (PERIOD, 1.5)):
        assert step_config(make_resolver("pinv"), VS, period, gain) is None
    for fields in ({"sign_policy": "preview"}, {"task_tolerance": 1e-3}, {"backend": "daqp"}):
        assert step_config(make_resolver("qp", build(QpParameters, fields)), VS, PERIOD, GAIN) is None, fields
    assert step_config(make_resolver("qp"), (VS,) * 7, PERIOD, GAIN) is None  # one v_s per joint
    monkeypatch.setitem(backends.BACKENDS, "nullspace", backends.BACKENDS["daqp"])  # fault injection
    assert step_config(make_resolver("qp"), VS, PERIOD, GAIN) is None
