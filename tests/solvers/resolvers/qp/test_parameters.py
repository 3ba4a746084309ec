import pytest

from solvers.resolvers import make_resolver
from solvers.resolvers.qp import BACKEND_NAMES, DEFAULT_CHAIN, QpParameters, QpResolver, UnknownBackendError


def test_defaults_are_valid_and_name_the_chain():
    p = QpParameters()
    assert p.backend == "nullspace" and p.sign_policy == "interval" and p.margin == 0.5 and p.dq_max is None
    assert p.max_acceleration == 0.05 and p.window_blend == 2.0
    keep = QpParameters.keep_signs()
    assert (keep.sign_policy, keep.margin, keep.max_acceleration, keep.window_blend) == ("keep", 0.01, None, 0.0)
    assert QpParameters.keep_signs(margin=0.2).margin == 0.2
    assert p.continuity_weight > 0
    assert p.chain == DEFAULT_CHAIN == tuple(name for name in BACKEND_NAMES if name != "qpsolvers")
    assert QpParameters(backend="osqp").chain[0] == "osqp"
    assert set(QpParameters(backend="osqp").chain) == set(DEFAULT_CHAIN)
    assert QpParameters(backend="osqp", fallbacks=("daqp",)).chain == ("osqp", "daqp")


def test_unknown_backend_names_the_field_and_the_choices():
    with pytest.raises(UnknownBackendError, match=r"QpParameters\.backend.*'gurobi'.*nullspace, daqp, proxsuite, osqp, qpsolvers"):
        QpParameters(backend="gurobi")
    with pytest.raises(UnknownBackendError, match=r"QpParameters\.fallbacks"):
        QpParameters(fallbacks=("osqp", "cplex"))
    assert issubclass(UnknownBackendError, ValueError)


def test_unknown_sign_policy_names_the_field_and_the_choices():
    with pytest.raises(ValueError, match=r"QpParameters\.sign_policy.*'random'.*keep, reference, current"):
        QpParameters(sign_policy="random")


@pytest.mark.parametrize(
    "field, value",
    [("continuity_weight", -1.0), ("slack_linear_weight", 0.0), ("slack_quadratic_weight", float("nan")),
     ("margin", -0.1), ("dq_max", 0.0), ("task_slack_weight", float("inf")), ("tolerance", 0.0), ("time_limit_s", -1.0)],
)
def test_bad_numbers_name_the_field(field, value):
    with pytest.raises(ValueError, match=rf"QpParameters\.{field}"):
        QpParameters(**{field: value})


def test_make_resolver_builds_the_qp_resolver():
    resolver = make_resolver("qp", QpParameters(backend="daqp"))
    assert isinstance(resolver, QpResolver) and resolver.name == "qp" and resolver.parameters.backend == "daqp"
    assert make_resolver("qp").parameters == QpParameters()
    with pytest.raises(TypeError):
        QpResolver({"backend": "osqp"})


def test_numeric_fields_become_plain_floats():
    """numpy scalars and ints are valid, and are stored as float: the closed form then runs on
    Python floats, and the details stay plain JSON."""
    import numpy as np

    p = QpParameters(dq_max=np.float64(0.5), margin=np.float64(0.02), continuity_weight=2, time_limit_s=np.float64(1e-2))
    for name in ("dq_max", "margin", "continuity_weight", "time_limit_s", "slack_linear_weight", "tolerance"):
        assert type(getattr(p, name)) is float, name
    assert p.dq_max == 0.5 and p.continuity_weight == 2.0 and p.margin == pytest.approx(0.02)
    assert QpParameters().dq_max is None and QpParameters().time_limit_s is None
