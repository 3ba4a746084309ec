"""Resolver choice and the parameter block of each resolver.

A request names its ``resolver`` and may carry the block for that resolver under the same name:
``{"resolver": "gpm", "gpm": {"lambda": -1.0}}``. The ``resolver`` field selects which block
applies; a block for another resolver is an error, not silently ignored. Defaults are read from the
solver dataclasses so the wire and the numerics cannot disagree.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, ValidationInfo, field_validator

from solvers.resolvers.gpm import GpmParameters
from solvers.resolvers.qp.parameters import BACKEND_NAMES, QpParameters
from solvers.resolvers.qp.signs import SIGN_POLICIES

from .common import WireModel

ResolverName = Literal["pinv", "gpm", "qp"]

_GPM_DEFAULTS = GpmParameters()


class GpmParams(WireModel):
    """Gradient projection with the continuous balanced proportional factor (paper eqs. 8-11)."""

    lambda_: float = Field(
        _GPM_DEFAULTS.lambda_,
        alias="lambda",
        ge=-1e3,
        le=1e3,
        allow_inf_nan=False,
        description="Amplification factor lambda of eq. 11 (signed: negative descends H of eq. 9). "
        "Dimensionless for factor 'balanced' and 'sun'; for 'constant' it is k itself.",
    )
    rho: float = Field(
        _GPM_DEFAULTS.rho,
        gt=0.0,
        le=1e3,
        allow_inf_nan=False,
        description="Constant rational factor rho of eq. 11 (> 0, keeps k_m finite), rad/s. Paper: 1e-4.",
    )
    factor: Literal["balanced", "sun", "constant"] = Field(
        _GPM_DEFAULTS.factor,
        description="Proportional factor: 'balanced' (eq. 11, the paper), 'sun' (Sun's k_c, eq. 1) "
        "or 'constant' (k = lambda).",
    )
    pole_guard: float = Field(
        _GPM_DEFAULTS.pole_guard,
        gt=0.0,
        lt=1.0,
        allow_inf_nan=False,
        description="Relative guard on |theta_dot_i^2 - v_s^2| near the pole of eq. 9 (dimensionless).",
    )


_QP_DEFAULTS = QpParameters()
#: Largest slack / task-slack weight accepted. At 1e12 the scaled QP is so ill-conditioned that no
#: backend's answer passes verification at some states (every resolve then ends at the pinv
#: fallback, after up to ~0.1 s of failed solves); up to 1e9 every backend answers (found while
#: fuzzing; tests/solvers/test_properties.py checks it).
QP_WEIGHT_LIMIT = 1e9


class QpParams(WireModel):
    """Slack QP in units of v_s (u = theta_dot / v_s): tracking + continuity + slack costs, task
    equality J u = x_dot / v_s, Stribeck floor sigma_i u_i + s_i >= 1 + margin, s >= 0, |u_i| <= dq_max / v_s.
    """

    backend: Literal[BACKEND_NAMES] = Field(
        _QP_DEFAULTS.backend, description="Backend that answers first; the others follow as fallbacks."
    )
    continuity_weight: float = Field(
        _QP_DEFAULTS.continuity_weight, ge=0.0, le=1e9, allow_inf_nan=False,
        description="w_c >= 0: weight of |theta_dot - theta_dot_now|^2 relative to |theta_dot - J^+ x_dot|^2.",
    )
    slack_linear_weight: float = Field(
        _QP_DEFAULTS.slack_linear_weight, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_1 > 0 per unit of floor slack (slack in units of v_s).",
    )
    slack_quadratic_weight: float = Field(
        _QP_DEFAULTS.slack_quadratic_weight, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_2 > 0 on |s|^2 (keeps the Hessian positive definite).",
    )
    margin: float = Field(
        _QP_DEFAULTS.margin, ge=0.0, le=10.0, allow_inf_nan=False,
        description="Floors sit at v_s (1 + margin); dimensionless, >= 0.",
    )
    sign_policy: Literal[SIGN_POLICIES] = Field(
        _QP_DEFAULTS.sign_policy, description="Which side of the non-convex floor each joint takes."
    )
    hysteresis: float = Field(
        _QP_DEFAULTS.hysteresis, ge=0.0, le=1e3, allow_inf_nan=False,
        description="sign_policy 'interval': how much farther (rad/s along ker J*) theta_dot_now's own "
        "band-free interval may be than the nearest one and still be kept.",
    )
    max_acceleration: float | None = Field(
        _QP_DEFAULTS.max_acceleration, gt=0.0, le=1e6, allow_inf_nan=False,
        description="sign_policy 'interval': each joint changes by at most this times the call period "
        "per call, rad/s^2, where the task allows (the simulator gives the period); null for no bound.",
    )
    window_blend: float = Field(
        _QP_DEFAULTS.window_blend, ge=0.0, le=1e3, allow_inf_nan=False,
        description="simulate/compare: ramp the optimisation in over this many seconds before t1 and "
        "out after t2 (0: switch at t1 and t2, as the paper does), s.",
    )
    dq_max: float | None = Field(
        _QP_DEFAULTS.dq_max, gt=0.0, le=1e3, allow_inf_nan=False,
        description="Joint speed limit |theta_dot_i| <= dq_max, rad/s; null for none.",
    )
    task_slack_weight: float = Field(
        _QP_DEFAULTS.task_slack_weight, gt=0.0, le=QP_WEIGHT_LIMIT, allow_inf_nan=False,
        description="w_t > 0 on |J u - x_dot / v_s|^2 when the task equality has to be relaxed.",
    )
    fallbacks: list[Literal[BACKEND_NAMES]] | None = Field(
        None, max_length=len(BACKEND_NAMES),
        description="Backends tried after 'backend' fails, in order; null: all others. The chain ends at pinv.",
    )
    tolerance: float = Field(
        _QP_DEFAULTS.tolerance, ge=1e-12, le=1e-2, allow_inf_nan=False,
        description="Solver accuracy in units of v_s (>= 1e-12: tighter only makes first-order solvers iterate to their limit).",
    )
    time_limit_s: float | None = Field(
        _QP_DEFAULTS.time_limit_s, gt=0.0, le=1.0, allow_inf_nan=False,
        description="Answers slower than this are rejected and the next backend is tried, s. Null: on "
        "/v1/resolve the server's limit (STRIBECK_RESOLVE_QP_TIME_LIMIT_SECONDS, default 0.02 s), "
        "in simulate/compare none (runs stay deterministic).",
    )


class ResolverChoice(WireModel):
    """A resolver and, optionally, its parameter block (missing block: the resolver's defaults)."""

    resolver: ResolverName = Field(
        description="'pinv' (J^+ x_dot, the baseline), 'gpm' (the paper, eqs. 8-11) or 'qp' (slack QP)."
    )
    gpm: GpmParams | None = Field(None, description="Parameters when resolver is 'gpm'.")
    qp: QpParams | None = Field(None, description="Parameters when resolver is 'qp'.")

    @field_validator("gpm", "qp")
    @classmethod
    def _block_matches_resolver(cls, value, info: ValidationInfo):
        resolver = info.data.get("resolver")
        if value is not None and resolver is not None and resolver != info.field_name:
            raise ValueError(
                f"a {info.field_name!r} parameter block was given but resolver is {resolver!r}; "
                "send only the block named like the resolver"
            )
        return value

    def parameter_block(self) -> GpmParams | QpParams | None:
        # Plain attribute reads: getattr(self, "pinv", None) goes through pydantic's __getattr__,
        # which raises (and catches) an AttributeError, ~2 us on every pinv resolve.
        resolver = self.resolver
        if resolver == "gpm":
            return self.gpm
        if resolver == "qp":
            return self.qp
        return None

