"""The joint limits of a request: the robot's, tightened by the request's ``limits`` block.

Wire <-> solver mapping only (the maths is :mod:`solvers.limits`): a looser or malformed override
is a 422 naming the field, never a silently widened limit.
"""

from __future__ import annotations

import math

from solvers.model import FreeFloatingModel
from solvers.robot import LIMIT_KINDS, JointLimits, LimitLooseningError, RobotDescriptionError

from .problems import ServiceError


def limits_to_wire(limits: JointLimits) -> dict:
    """The ``limits`` block of /v1/robots/{name}: null lists for absent kinds, null entries for none."""
    out = {}
    for kind in LIMIT_KINDS:
        values = getattr(limits, kind)
        out[kind] = None if all(math.isinf(v) for v in values) else [v if math.isfinite(v) else None for v in values]
    return out


def request_limits(model: FreeFloatingModel, overrides, field_prefix: str = "") -> JointLimits:
    """The robot's limits with the request's ``limits`` block applied (tighter only)."""
    limits = model.limits
    if overrides is None:
        return limits
    changes = {kind: getattr(overrides, kind) for kind in LIMIT_KINDS}
    try:
        return limits.tightened(changes)
    except LimitLooseningError as exc:
        raise ServiceError(422, str(exc), field=f"{field_prefix}limits.{exc.kind}", code="limit_loosened") from None
    except RobotDescriptionError as exc:
        kind = next((k for k in LIMIT_KINDS if k in str(exc)), None)
        field = f"{field_prefix}limits" + (f".{kind}" if kind else "")
        raise ServiceError(422, str(exc), field=field, code="invalid_limits") from None
