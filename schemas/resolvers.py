"""Resolver choice on the wire: the registry of each resolver's request block and details block.

A request names its ``resolver`` and may carry the block for that resolver under the same name:
``{"resolver": "gpm", "gpm": {"lambda": -1.0}}``. Every model that carries such a choice (a
resolve request, a simulation, a compare entry) is a *discriminated union* on ``resolver``:
one variant per registered resolver, built by :func:`choice_union` (``ResolverChoice`` itself, the
choice alone, is :data:`schemas.resolve.ResolverChoice`), so the OpenAPI document shows
a ``discriminator`` with one mapping entry per resolver, and a block for another resolver is an
error, not silently ignored.

This module is the wire half of the resolver registry (:func:`register_wire`); the numeric half is
:mod:`solvers.resolvers.registry`, and :mod:`service.resolvers` binds the two by name. The wire
models hold their own defaults and bounds (this package imports no numerics); a test checks that
each block's fields and defaults are those of the solver's parameter dataclass. A resolver must be
registered before the first union is built (importing :mod:`schemas.resolve` or
:mod:`schemas.simulation` builds them): :func:`register_wire` refuses a late entry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union

from pydantic import Discriminator, Field, Tag, create_model

from .common import ONE_OR_PER_JOINT_TAGS, WireModel

#: Every QP backend, in the default fallback order (``qpsolvers`` is left out of that order: it is
#: there to be chosen). The solvers' list is :data:`solvers.resolvers.qp.BACKEND_NAMES`; a test
#: checks that the two agree.
QP_BACKENDS = ("nullspace", "daqp", "proxsuite", "osqp", "qpsolvers")
#: Sign policies of the QP floor (:mod:`solvers.resolvers.qp.signs`).
QP_SIGN_POLICIES = ("keep", "reference", "current", "interval", "preview")


class GpmParams(WireModel):
    """Gradient projection with the continuous balanced proportional factor (paper eqs. 8-11)."""

    lambda_: float = Field(
        -1.0,
        alias="lambda",
        ge=-1e3,
        le=1e3,
        allow_inf_nan=False,
        description="Amplification factor lambda of eq. 11 (signed: negative descends H of eq. 9). "
        "Dimensionless for factor 'balanced' and 'sun'; for 'constant' it is k itself.",
    )
    rho: float = Field(
        1e-4,
        gt=0.0,
        le=1e3,
        allow_inf_nan=False,
        description="Constant rational factor rho of eq. 11 (> 0, keeps k_m finite), rad/s. Paper: 1e-4.",
    )
    factor: Literal["balanced", "sun", "constant"] = Field(
        "balanced",
        description="Proportional factor: 'balanced' (eq. 11, the paper), 'sun' (Sun's k_c, eq. 1) "
        "or 'constant' (k = lambda).",
    )
    pole_guard: float = Field(
        1e-6,
        gt=0.0,
        lt=1.0,
        allow_inf_nan=False,
        description="Relative guard on |theta_dot_i^2 - v_s^2| near the pole of eq. 9 (dimensionless).",
    )


class GpmDetails(WireModel):
    """What the gradient projection did (eqs. 8-11). Values are null only if not finite."""

    k_m: float | None = Field(description="Proportional factor used (0 when gated off by gamma).")
    lambda_: float | None = Field(alias="lambda", description="Amplification factor used (0 when gamma >= 0).")
    gamma: float | None = Field(description="Motion optimisation parameter: first-order change of H along the step.")
    H: float | None = Field(description="Performance index of eq. 9 at theta_dot_now, (rad/s)^-4.")
    null_space_gradient_norm: float | None = Field(description="||(I - J^+ J) grad H||.")
    factor: str = Field(description="Proportional factor kind: balanced | sun | constant.")


#: Largest slack / task-slack weight accepted. At 1e12 the scaled QP is so ill-conditioned that no
#: backend's answer passes verification at some states (every resolve then ends at the pinv
#: fallback, after up to ~0.1 s of failed solves); up to 1e9 every backend answers (found while
#: fuzzing; tests/solvers/test_properties.py checks it).
QP_WEIGHT_LIMIT = 1e9


#: Smallest qp.dq_max, rad/s (``solvers.resolvers.qp.parameters.MIN_DQ_MAX``, checked by a test).
MIN_DQ_MAX = 1e-9
#: Smallest qp.preview_step, s (``solvers.resolvers.qp.parameters.MIN_PREVIEW_STEP``, checked by a test).
MIN_PREVIEW_STEP = 0.01


class QpParams(WireModel):
    """Slack QP in units of v_s (u = theta_dot / v_s): tracking + continuity + slack costs, task
    equality J u = x_dot / v_s, Stribeck floor sigma_i u_i + s_i >= 1 + margin, s >= 0, |u_i| <= dq_max / v_s.
    """

    backend: Literal[QP_BACKENDS] = Field(
        "nullspace", description="Backend that answers first; the others follow as fallbacks. 'qpsolvers' "
        "calls the solver named by 'solver' through the qpsolvers package."
    )
    continuity_weight: float = Field(
        1.0, ge=0.0, le=1e9, allow_inf_nan=False,
        description="w_c >= 0: weight of |theta_dot - theta_dot_now|^2 relative to |theta_dot - J^+ x_dot|^2.",
    )
    slack_linear_weight: float = Field(
        1e3, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_1 > 0 per unit of floor slack (slack in units of v_s).",
    )
    slack_quadratic_weight: float = Field(
        1.0, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_2 > 0 on |s|^2 (keeps the Hessian positive definite).",
    )
    margin: float = Field(
        0.5, ge=0.0, le=10.0, allow_inf_nan=False,
        description="Floors sit at v_s (1 + margin); dimensionless, >= 0.",
    )
    sign_policy: Literal[QP_SIGN_POLICIES] = Field(
        "interval", description="Which side of the non-convex floor each joint takes. 'interval': the "
        "band-free stretch of ker J* nearest the present velocity; 'preview': simulate/compare plan the "
        "null-space motion over the next preview_horizon seconds of the path (on /v1/resolve, one step "
        "with no path known, it answers as 'interval')."
    )
    hysteresis: float = Field(
        0.0, ge=0.0, le=1e3, allow_inf_nan=False,
        description="sign_policy 'interval': how much farther (rad/s along ker J*) theta_dot_now's own "
        "band-free interval may be than the nearest one and still be kept.",
    )
    max_acceleration: float | None = Field(
        0.05, gt=0.0, le=1e6, allow_inf_nan=False,
        description="sign_policy 'interval': each joint changes by at most this times the call period "
        "per call, rad/s^2, where the task allows (the simulator gives the period); null for no bound.",
    )
    preview_horizon: float = Field(
        1.0, gt=0.0, le=100.0, allow_inf_nan=False,
        description="sign_policy 'preview': how far ahead the plan looks, s (at most 100 preview steps, "
        "at least one).",
    )
    preview_step: float = Field(
        0.1, ge=MIN_PREVIEW_STEP, le=10.0, allow_inf_nan=False,
        description="sign_policy 'preview': time between predicted tasks and between two plans, s.",
    )
    window_blend: float = Field(
        2.0, ge=0.0, le=1e3, allow_inf_nan=False,
        description="simulate/compare: ramp the optimisation in over this many seconds before t1 and "
        "out after t2 (0: switch at t1 and t2, as the paper does), s.",
    )
    task_tolerance: float | None = Field(
        None, gt=0.0, le=1.0, allow_inf_nan=False,
        description="sign_policy 'interval' or 'preview': where no theta_dot meets the task exactly with "
        "every joint clear of the band within the call's reach, answer one with every joint clear and "
        "||J* theta_dot - x_dot|| at most this (the twist's mixed m/s and rad/s, inertial frame), "
        "status 'degraded'; null (default): never relax the task.",
    )
    dq_max: float | None = Field(
        None, ge=MIN_DQ_MAX, le=1e3, allow_inf_nan=False,
        description="Extra uniform speed cap |theta_dot_i| <= dq_max, rad/s, on top of the robot's "
        "joint limits (which always apply); null for none.",
    )
    task_slack_weight: float = Field(
        1e4, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_t > 0 on |J u - x_dot / v_s|^2 when the task equality has to be relaxed.",
    )
    fallbacks: list[Literal[QP_BACKENDS]] | None = Field(
        None, max_length=len(QP_BACKENDS),
        description="Backends tried after 'backend' fails, in order; null: every other installed backend "
        "but 'qpsolvers'. The chain ends at pinv.",
    )
    tolerance: float = Field(
        1e-9, ge=1e-12, le=1e-2, allow_inf_nan=False,
        description="Solver accuracy in units of v_s (>= 1e-12: tighter only makes first-order solvers iterate to their limit).",
    )
    time_limit_s: float | None = Field(
        None, gt=0.0, le=1.0, allow_inf_nan=False,
        description="Answers slower than this are rejected and the next backend is tried, s. Null: on "
        "/v1/resolve the server's limit (STRIBECK_RESOLVE_QP_TIME_LIMIT_SECONDS, default 0.02 s), "
        "in simulate/compare none (runs stay deterministic).",
    )
    solver: str | None = Field(
        None, min_length=1, max_length=64,
        description="Solver of the 'qpsolvers' backend: any of qpsolvers' installed solvers (daqp, osqp, "
        "proxqp, ...); null: daqp, else proxqp, else osqp. Only with 'qpsolvers' as backend or fallback.",
    )


class QpFallback(WireModel):
    backend: str = Field(description="Backend whose answer was rejected.")
    reason: str = Field(description="Why (solver status, failed verification, time limit, ...).")


class QpDetails(WireModel):
    """What the slack QP did."""

    backend: str = Field(description="Backend that produced the answer (after any fallback).")
    solver_status: str = Field(description="The backend's own status string.")
    iterations: int | None = Field(None, description="Backend iterations, when it reports them.")
    slack: list[float | None] = Field(description="Floor slack per joint, rad/s (0: floor met).")
    signs: list[int] = Field(description="Direction chosen per joint for the floor: -1 or +1.")
    objective: float | None = Field(None, description="Objective value at the solution.")
    stage: str = Field("", description="Which problem answered: hard floors, floors with slack, or task relaxed.")
    floor: float | None = Field(None, description="Floor |theta_dot_i| >= v_s (1 + margin) in force, rad/s.")
    task_slack_norm: float | None = Field(None, description="||J* theta_dot - x_dot|| allowed by a relaxed task (0: exact).")
    fallbacks: list[QpFallback] = Field(default_factory=list, description="Backends tried and rejected before the answer, in order.")
    verified: bool | None = Field(None, description="The returned theta_dot was checked against the constraints.")


@dataclass(frozen=True)
class WireResolver:
    """The wire side of one resolver.

    Attributes:
        name: the ``resolver`` value (the union's tag) and the name of its block.
        description: one line for the ``resolver`` field of its variant.
        parameters: the block's model (``{"gpm": {...}}``), or None when the resolver takes none.
        details: the model of ``diagnostics.<name>`` in a resolve response, or None.
    """

    name: str
    description: str
    parameters: type[WireModel] | None = None
    details: type[WireModel] | None = None


_RESOLVERS: dict[str, WireResolver] = {}
_built_unions: list[str] = []


def register_wire(entry: WireResolver) -> WireResolver:
    """Add a resolver to the wire. Refused once a union has been built: the request models would
    not know it."""
    if _built_unions:
        raise RuntimeError(
            f"wire resolver {entry.name!r} registered after the request models were built "
            f"({', '.join(_built_unions)}): register it before importing schemas.resolve or schemas.simulation"
        )
    _RESOLVERS[entry.name] = entry
    return entry


def wire_resolvers() -> dict[str, WireResolver]:
    """Registered wire entries by name, in registration order."""
    return dict(_RESOLVERS)


def wire_resolver(name: str) -> WireResolver:
    return _RESOLVERS[name]


def _variant(host: type[WireModel], prefix: str, entry: WireResolver, default: bool = False) -> type[WireModel]:
    description = f"{entry.description} The default when resolver is omitted." if default else entry.description
    resolver = Field(entry.name, description=description) if default else Field(description=description)
    fields: dict[str, Any] = {"resolver": (Literal[entry.name], resolver)}
    if entry.parameters is not None:
        fields[entry.name] = (
            entry.parameters | None,
            Field(None, description=f"Parameters of {entry.name!r}; missing: its defaults."),
        )
    name = prefix + entry.name.title().replace("_", "")
    return create_model(name, __base__=host, __module__=host.__module__, __doc__=host.__doc__, **fields)


def choice_union(host: type[WireModel], prefix: str, default: str | None = None) -> Any:
    """``host``'s fields plus a resolver choice, as a discriminated union on ``resolver``.

    One variant per registered resolver, named ``prefix`` + the resolver's name (``ResolveRequestGpm``),
    each with ``resolver`` fixed to that name and the optional block of that resolver.

    With ``default`` (a registered name) ``resolver`` may be omitted and means ``default``: that
    variant's ``resolver`` has the default, and the union is told apart by a callable discriminator
    (the ``resolver`` given, else ``default``). Its JSON schema is then a ``oneOf`` without an OpenAPI
    ``discriminator`` (which requires the tag in every body), and it is still exact: a body without
    ``resolver`` matches the default's variant only, since every other one requires its tag.
    """
    _built_unions.append(prefix)
    if default is None:
        variants = tuple(_variant(host, prefix, entry) for entry in _RESOLVERS.values())
        return Annotated[Union[variants], Field(discriminator="resolver")]
    if default not in _RESOLVERS:
        raise ValueError(f"default resolver {default!r} is not registered")
    tagged = tuple(Annotated[_variant(host, prefix, entry, entry.name == default), Tag(entry.name)]
                   for entry in _RESOLVERS.values())
    return Annotated[Union[tagged], Discriminator(_resolver_or(default))]


def _resolver_or(default: str):
    """The tag of a body: its ``resolver`` (any value: an unknown one is ``union_tag_invalid``), else ``default``."""
    def tag(value: Any) -> Any:
        if isinstance(value, dict):
            return value.get("resolver", default)
        return getattr(value, "resolver", default)

    return tag


def _message_for_another_block(block: str, resolver: Any) -> str:
    return (f"a {block!r} parameter block was given but resolver is {resolver!r}; "
            "send only the block named like the resolver")


def client_errors(errors: list[dict], root_is_choice: bool) -> list[dict]:
    """pydantic's errors for a body holding resolver choices, located as the client wrote the body.

    pydantic puts the union's tag into an error's location (``("gpm", "q", 3)`` for ``q[3]`` of a
    gpm request): it is dropped. It sits where a choice is: at the start of the location when the
    body itself is a choice (``root_is_choice``), or right after a list index (``requests[2]``,
    ``resolvers[0]``). A missing or unknown ``resolver`` is reported at that field, and a block of
    another resolver says so. The tag of a one-value-or-per-joint field (:func:`schemas.common.one_or_per_joint`)
    is dropped as well: ``stribeck_velocity[3]``, not ``stribeck_velocity.per joint[3]``.
    """
    names = _RESOLVERS.keys()
    out = []
    for error in errors:
        loc, kind = [part for part in error.get("loc", ()) if part not in ONE_OR_PER_JOINT_TAGS], error.get("type")
        error = dict(error)
        tag, at = None, 0
        for i, part in enumerate(loc):
            if isinstance(part, str) and part in names and (i > 0 and isinstance(loc[i - 1], int) or i == 0 and root_is_choice):
                tag, at = loc.pop(i), i
                break
        if kind == "union_tag_not_found":
            loc.append("resolver")
            error.update(type="missing", msg="Field required")
        elif kind == "union_tag_invalid":
            loc.append("resolver")
            choices = [repr(name) for name in names]
            error.update(type="literal_error", msg=f"Input should be {', '.join(choices[:-1])} or {choices[-1]}")
        elif kind == "extra_forbidden" and tag is not None and len(loc) == at + 1 and loc[at] in names:
            error.update(type="value_error", msg=_message_for_another_block(loc[-1], tag))
        error["loc"] = tuple(loc)
        out.append(error)
    return out


register_wire(WireResolver("pinv", "J^+ x_dot, the minimum-norm baseline."))
register_wire(WireResolver("gpm", "The paper's gradient projection method (eqs. 8-11).", GpmParams, GpmDetails))
register_wire(WireResolver("qp", "The slack QP: floors |theta_dot_i| >= v_s as constraints.", QpParams, QpDetails))
