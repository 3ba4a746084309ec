"""Wire models <-> solver objects: requests become solver calls, results become JSON-ready dicts.

No numerics here beyond representation changes (lists <-> arrays, rotation matrix -> quaternion).
Numbers leave as plain floats; a non-finite value in a resolver's detail block leaves as null (JSON
has no NaN), the common diagnostics are guaranteed finite by :func:`solvers.resolvers.resolve`.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
import pinocchio as pin

from schemas.kinematics import KinematicsRequest
from schemas.resolve import ResolveRequest
from schemas.resolvers import GpmParams, QpParams, ResolverChoice
from solvers.model import FreeFloatingModel
from solvers.resolvers.qp.parameters import QpParameters
from solvers.resolvers import GpmParameters, ResolveResult, Resolver, make_resolver, resolve

from .problems import ServiceError


def _finite(value: Any) -> float | None:
    if type(value) is float:  # the common case, without float() and its try
        return value if _isfinite(value) else None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if _isfinite(number) else None


_isfinite = math.isfinite


def solver_parameters(choice: ResolverChoice, qp_time_limit: float | None = None):
    """The solver's parameter dataclass for the request's block (None: the resolver's defaults).

    ``qp_time_limit`` (s) replaces an unset QP ``time_limit_s``: the resolve routes run on the event
    loop, where one slow solve would stall every other client.
    """
    return solver_parameters_of(choice.resolver, choice.parameter_block(), qp_time_limit)


def solver_parameters_of(name: str, block, qp_time_limit: float | None = None):
    """:func:`solver_parameters` for a resolver ``name`` and its (possibly absent) wire block."""
    if block is None and name == "qp" and qp_time_limit is not None:
        block = QpParams()
    if block is None:
        return None
    if isinstance(block, GpmParams):
        return GpmParameters(**block.model_dump())
    if isinstance(block, QpParams):
        values = block.model_dump()
        if values["fallbacks"] is not None:
            values["fallbacks"] = tuple(values["fallbacks"])
        if values["time_limit_s"] is None:
            values["time_limit_s"] = qp_time_limit
        return QpParameters(**values)
    raise TypeError(type(block).__name__)


@lru_cache(maxsize=256)
def _cached_resolver(name: str, parameters) -> Resolver:
    return make_resolver(name, parameters)


@lru_cache(maxsize=16)
def _default_resolver(name: str, qp_time_limit: float | None) -> Resolver:
    """The resolver of a request with no parameter block: the hot path of /v1/resolve (~0.3 us to
    look up, against ~7 us to build and hash a QpParameters just to find the cache entry)."""
    return make_resolver(name, solver_parameters_of(name, None, qp_time_limit))


def resolver_for(choice: ResolverChoice, field_prefix: str = "", qp_time_limit: float | None = None) -> Resolver:
    """Build (or reuse: parameter dataclasses are frozen, hence hashable) the requested resolver."""
    try:
        if choice.parameter_block() is None:
            return _default_resolver(choice.resolver, qp_time_limit if choice.resolver == "qp" else None)
        return _cached_resolver(choice.resolver, solver_parameters(choice, qp_time_limit))
    except ImportError as exc:
        raise ServiceError(503, f"resolver {choice.resolver!r} is not available on this server ({exc.name})",
                           field=f"{field_prefix}resolver", code="resolver_unavailable") from None
    except ValueError as exc:  # UnknownBackendError and parameter checks of the solver dataclasses
        block = f"{field_prefix}{choice.resolver}"
        raise ServiceError(422, str(exc), field=block, code="invalid_parameters") from None


def configuration(model: FreeFloatingModel, q, base) -> np.ndarray:
    # The wire lists go straight in: configuration() copies them into its float array anyway, and
    # an np.asarray of the list first only adds a conversion (~0.3 us).
    if base is None:
        return model.configuration(q)
    return model.configuration(q, base.position, base.orientation)


def _gpm_block(details: dict) -> dict:
    return {
        "k_m": _finite(details.get("k_m")),
        "lambda": _finite(details.get("lambda")),
        "gamma": _finite(details.get("gamma")),
        "H": _finite(details.get("H")),
        "null_space_gradient_norm": _finite(details.get("null_space_gradient_norm")),
        "factor": str(details.get("factor", "")),
    }


def _flat(values) -> list:
    """The values of a vector detail as a flat sequence. The QP's details are flat lists already
    (solvers.resolvers.qp.resolver._details), which np.ravel would copy into an array for ~1.4 us."""
    return values if type(values) is list else np.ravel(values).tolist()


def _qp_block(details: dict) -> dict:
    iterations = details.get("iterations")
    verified = details.get("verified")
    return {
        "backend": str(details.get("backend", "")),
        "solver_status": str(details.get("solver_status", "")),
        "iterations": int(iterations) if isinstance(iterations, (int, np.integer)) else None,
        "slack": [_finite(v) for v in _flat(details.get("slack", []))],
        "signs": [int(v) for v in _flat(details.get("signs", []))],
        "objective": _finite(details.get("objective")),
        "stage": str(details.get("stage", "")),
        "floor": _finite(details.get("floor")),
        "task_slack_norm": _finite(details.get("task_slack_norm")),
        "fallbacks": [
            {"backend": str(f.get("backend", "")), "reason": str(f.get("reason", ""))} if isinstance(f, dict)
            else {"backend": str(f), "reason": ""}
            for f in details.get("fallbacks", []) or []
        ],
        "verified": bool(verified) if verified is not None else None,
    }


def fallback_count(result: ResolveResult) -> int:
    return len(result.details.get("fallbacks", []) or []) if result.resolver == "qp" else 0


def result_to_wire(result: ResolveResult, stribeck_velocity: float) -> dict:
    d = result.diagnostics
    diagnostics = {
        "task_residual": d.task_residual,
        "sigma_min": d.sigma_min,
        "damping": d.damping,
        "min_abs_dq": d.min_abs_dq,
        "joints_below_stribeck": list(d.joints_below_stribeck),
        "solve_time_us": d.solve_time_us,
        "notes": list(d.notes),
        "gpm": _gpm_block(result.details) if result.resolver == "gpm" and result.details else None,
        "qp": _qp_block(result.details) if result.resolver == "qp" and result.details else None,
    }
    return {
        "dq": result.dq.tolist(),
        "status": str(result.status),
        "resolver": result.resolver,
        "stribeck_velocity": stribeck_velocity,
        "diagnostics": diagnostics,
    }


def run_resolve(
    model: FreeFloatingModel, request: ResolveRequest, field_prefix: str = "", qp_time_limit: float | None = None
) -> ResolveResult:
    """One resolve: J* at the request's state, then the chosen resolver through ``resolve``."""
    resolver = resolver_for(request, field_prefix, qp_time_limit)
    jacobian = model.generalized_jacobian(configuration(model, request.q, request.base))
    return resolve(
        resolver,
        jacobian,
        np.asarray(request.twist, dtype=float),
        np.asarray(request.dq, dtype=float),
        stribeck_velocity_of(model, request.stribeck_velocity),
        optimise=request.window_active,
    )


def stribeck_velocity_of(model: FreeFloatingModel, requested: float | None) -> float:
    return float(requested) if requested is not None else float(model.robot.stribeck_velocity)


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
    """The simulator's Scenario: paper defaults, the robot's v_s, then the request's overrides.

    Raises :class:`ServiceError` 422 naming the field when the simulator rejects a combination.
    """
    from solvers.simulation import Scenario, ScenarioError

    # A duration without a window scales the window: Scenario.with_changes's rule, also the CLI's.
    changes: dict[str, Any] = {"stribeck_velocity": float(model.robot.stribeck_velocity)}
    for name in ("duration", "control_period", "window", "q0", "target_pose", "orientation_convention",
                 "task", "clik_gain", "stribeck_velocity", "seed", "plant", "physics_step", "friction_scale"):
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
        return Scenario().with_changes(**changes)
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
