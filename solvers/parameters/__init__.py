"""The resolvers' parameters and details, and the registry that names them: no numerics here.

One definition per parameter (:mod:`.fields`): each resolver's parameter dataclass holds its
fields with their bounds and descriptions, and the wire models derive from it (the request block
``{"qp": {...}}`` and ``diagnostics.qp``), so the HTTP API, the client and the solvers read one
source. This package imports only the standard library: the wire models (:mod:`schemas`) and the
client import it without Pinocchio, numpy or scipy. The resolvers themselves are in
:mod:`solvers.resolvers`.
"""

from .fields import ParameterError, check, detail, parameter
from .gpm import GpmDetails, GpmParameters
from .pinv import PinvParameters
from .qp import AdvancedQp, PreviewSettings, QpDetails, QpFallback, QpParameters
from .registry import (
    ResolverSpec,
    UnknownResolverError,
    make_resolver,
    register,
    resolver_names,
    resolver_spec,
    resolver_specs,
    unregister,
)

register(ResolverSpec("pinv", "J^+ x_dot, the minimum-norm baseline.", PinvParameters,
                      "solvers.resolvers.pinv:PinvResolver"))
register(ResolverSpec("gpm", "The paper's gradient projection method (eqs. 8-11).", GpmParameters,
                      "solvers.resolvers.gpm:GpmResolver", GpmDetails))
register(ResolverSpec("qp", "The slack QP: floors |theta_dot_i| >= v_s as constraints.", QpParameters,
                      "solvers.resolvers.qp.resolver:QpResolver", QpDetails,
                      readiness="solvers.resolvers.qp.resolver:readiness_variants", window_blend=2.0))

__all__ = [
    "AdvancedQp", "GpmDetails", "GpmParameters", "ParameterError", "PinvParameters", "PreviewSettings", "QpDetails",
    "QpFallback", "QpParameters", "ResolverSpec", "UnknownResolverError", "check", "detail", "make_resolver",
    "parameter", "register", "resolver_names", "resolver_spec", "resolver_specs", "unregister",
]
