"""Wire models <-> solver objects: requests become solver calls, results become JSON-ready dicts.

No numerics here beyond representation changes (lists <-> arrays, rotation matrix -> quaternion).
Numbers leave as plain floats; a non-finite value in a resolver's details leaves as null (orjson
writes NaN and infinities so; JSON has none), the common diagnostics are guaranteed finite by
:func:`solvers.resolvers.resolve`. Resolver parameters and details go through the registry
binding of :mod:`service.resolvers`, with no per-resolver code here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from schemas.kinematics import KinematicsRequest
from solvers.model import FreeFloatingModel
from solvers.resolvers import Resolver, ResolveResult
from solvers.stepping import CommandStepper, StepSettings

from .joint_limits import request_limits
from .problems import ServiceError
from .resolvers import detail_blocks, fallback_count, resolver_for

__all__ = ["fallback_count", "resolver_for"]  # re-exported for the routers


def configuration(model: FreeFloatingModel, q, base) -> np.ndarray:
    # The wire lists go straight in: configuration() copies them into its float array anyway, and
    # an np.asarray of the list first only adds a conversion (~0.3 us).
    if base is None:
        return model.configuration(q)
    return model.configuration(q, base.position, base.orientation)


def result_to_wire(result: ResolveResult, stribeck_velocity: float | list[float]) -> dict:
    d = result.diagnostics
    diagnostics = {
        "task_residual": d.task_residual,
        "sigma_min": d.sigma_min,
        "damping": d.damping,
        "min_abs_dq": d.min_abs_dq,
        "joints_below_stribeck": list(d.joints_below_stribeck),
        "solve_time_us": d.solve_time_us,
        "notes": [note.to_wire() for note in d.notes],
        "limited_joints": list(d.limited_joints),
        "limit_scale": d.limit_scale,
        **detail_blocks(result.resolver, result.details),
    }
    return {
        "dq": result.dq.tolist(),
        "status": str(result.status),
        "resolver": result.resolver,
        "stribeck_velocity": stribeck_velocity,
        "diagnostics": diagnostics,
    }


def step_settings(model: FreeFloatingModel, request, field_prefix: str = "") -> StepSettings:
    """The stepper settings of a resolve request or a stream's opening frame: v_s, the joint
    limits (the robot's, tightened by ``limits``), ``control_period`` and ``position_limit_gain``."""
    return StepSettings(stribeck_velocity_of(model, request.stribeck_velocity),
                        request_limits(model, request.limits, field_prefix), request.control_period,
                        request.position_limit_gain)


def step_command(stepper: CommandStepper, model: FreeFloatingModel, state) -> ResolveResult:
    """One command of ``stepper`` for a state (a resolve request or a stream step: ``q``, ``dq``,
    ``base``, ``twist``, ``window_weight``, ``window_active``): J* at the state, then the step."""
    jacobian = model.generalized_jacobian(configuration(model, state.q, state.base))
    weight = state.window_weight if state.window_active else 0.0
    return stepper.step(jacobian, np.asarray(state.twist, dtype=float), state.q, np.asarray(state.dq, dtype=float),
                        weight)


@dataclass(frozen=True)
class StepSetup:
    """What a resolve request's answer depends on besides its state: the robot's model, the
    resolver and the step settings. All three are immutable, so the entries of a batch that agree
    on them share one setup (:func:`service.routers.resolve.setup_key`); each entry still gets its
    own stepper."""

    model: FreeFloatingModel
    resolver: Resolver
    settings: StepSettings


def step_setup(model: FreeFloatingModel, request, field_prefix: str = "", time_limit: float | None = None) -> StepSetup:
    """The setup of a resolve request on ``model``: its resolver first, then its step settings, so
    a request wrong in both is refused for the resolver, as it always was."""
    resolver = resolver_for(request, field_prefix, time_limit)
    return StepSetup(model, resolver, step_settings(model, request, field_prefix))


def resolve_state(setup: StepSetup, state) -> ResolveResult:
    """One command for ``state`` (a resolve request) by a fresh stepper without history: no state
    carries over from another request, whatever setup they share."""
    stepper = CommandStepper(setup.resolver, setup.settings, setup.model.dof, history=False)
    return step_command(stepper, setup.model, state)


def run_resolve(model: FreeFloatingModel, request, field_prefix: str = "", time_limit: float | None = None) -> ResolveResult:
    """One resolve (``request``: a variant of :data:`schemas.resolve.ResolveChoice`): one step of a
    stepper without history (:mod:`solvers.stepping`), the simulator's per-step logic for one
    independent state."""
    return resolve_state(step_setup(model, request, field_prefix, time_limit), request)


def stribeck_velocity_of(model: FreeFloatingModel, requested: float | None) -> float | list[float]:
    """The request's v_s, else the robot's: one value, or one per joint (rad/s, m/s if prismatic)."""
    if requested is not None:
        return float(requested)
    robot_value = model.robot.stribeck_velocity
    return list(robot_value) if isinstance(robot_value, tuple) else float(robot_value)


def kinematics_to_wire(model: FreeFloatingModel, request: KinematicsRequest) -> dict:
    kin = model.kinematics(configuration(model, request.q, request.base))
    jacobian = kin.generalized_jacobian
    quaternion = pin.Quaternion(kin.ee_rotation).coeffs()  # [x, y, z, w]
    return {
        "robot": request.robot,
        "end_effector": {"position": kin.ee_position.tolist(), "orientation": quaternion.tolist()},
        "generalized_jacobian": jacobian.tolist(),
        "fixed_base_jacobian": kin.fixed_base_jacobian.tolist(),
        "base_jacobian": kin.base_jacobian.tolist(),
        "base_jacobian_frame": "base",
        "sigma_min": kin.sigma_min,
        "manipulability": kin.manipulability,
    }



def scenario_for(model: FreeFloatingModel, overrides) -> "Scenario":
    """The simulator's Scenario: paper defaults, the robot's v_s and ``[defaults]``, then the request's overrides.

    Raises :class:`ServiceError` 422 naming the field when the simulator rejects a combination.
    """
    from solvers.simulation import Scenario, ScenarioError

    # A duration without a window scales the window: Scenario.with_changes's rule, also the CLI's.
    changes: dict[str, Any] = {}
    for name in ("duration", "control_period", "window", "window_blend", "q0", "target_pose", "orientation_convention",
                 "task", "clik_gain", "stribeck_velocity", "seed", "plant", "physics_step", "friction_scale",
                 "position_limit_gain", "goal_position_tolerance", "goal_orientation_tolerance"):
        value = getattr(overrides, name)
        if value is not None:
            changes[name] = tuple(value) if isinstance(value, list) else value
    if overrides.base is not None:
        changes["base_position"] = tuple(overrides.base.position)
        changes["base_orientation"] = tuple(overrides.base.orientation)
    if overrides.friction is not None:
        friction = overrides.friction.model_dump(exclude_none=True)
        if friction:
            changes["friction"] = friction
    if overrides.servo is not None:
        servo = overrides.servo.model_dump(exclude_none=True)
        if servo:
            changes["servo"] = servo
    try:
        return Scenario.for_robot(model.robot, changes)
    except ScenarioError as exc:
        raise scenario_problem(exc) from None


def scenario_problem(exc) -> ServiceError:
    """422 naming the field of a :class:`solvers.simulation.ScenarioError` ("field: message")."""
    return ServiceError(422, str(exc).split(": ", 1)[-1], field=exc.field, code="invalid_scenario")


def compare_labels(entries) -> list[str]:
    """The name of each compare variant: its label, else its resolver; a repeated name gets
    ``#2``, ``#3``, ... so every variant is told apart (HTTP and CLI alike)."""
    labels, seen = [], {}
    for entry in entries:
        base = entry.label or entry.resolver
        seen[base] = seen.get(base, 0) + 1
        labels.append(base if seen[base] == 1 else f"{base}#{seen[base]}")
    return labels
