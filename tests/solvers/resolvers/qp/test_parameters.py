import numpy as np
import pytest

from solvers.parameters import AdvancedQp, ParameterError, PreviewSettings
from solvers.resolvers import make_resolver
from solvers.resolvers.qp import BACKEND_NAMES, DEFAULT_CHAIN, QpParameters, QpResolver, UnknownBackendError
from solvers.resolvers.qp.backends import chain_of


def test_defaults_are_valid_and_name_the_chain():
    p = QpParameters()
    assert p.backend == "nullspace" and p.sign_policy == "interval" and p.margin == 0.5
    assert p.max_acceleration == 0.05 and p.preview == PreviewSettings() and p.advanced == AdvancedQp()
    keep = QpParameters.keep_signs()
    assert (keep.sign_policy, keep.margin, keep.max_acceleration) == ("keep", 0.01, None)
    assert QpParameters.keep_signs(margin=0.2).margin == 0.2
    assert p.continuity_weight > 0
    assert chain_of(p) == DEFAULT_CHAIN == tuple(name for name in BACKEND_NAMES if name != "qpsolvers")
    assert chain_of(QpParameters(backend="osqp"))[0] == "osqp"
    assert set(chain_of(QpParameters(backend="osqp"))) == set(DEFAULT_CHAIN)
    assert chain_of(QpParameters(backend="osqp", fallbacks=("daqp",))) == ("osqp", "daqp")


def test_unknown_backend_names_the_field_and_the_choices():
    with pytest.raises(ParameterError, match=r"QpParameters\.backend.*nullspace, daqp, proxsuite, osqp, qpsolvers.*'gurobi'"):
        QpParameters(backend="gurobi")
    with pytest.raises(ParameterError, match=r"QpParameters\.fallbacks"):
        QpParameters(fallbacks=("osqp", "cplex"))
    assert issubclass(UnknownBackendError, ParameterError) and issubclass(ParameterError, ValueError)


def test_unknown_sign_policy_names_the_field_and_the_choices():
    with pytest.raises(ParameterError, match=r"QpParameters\.sign_policy.*keep, interval, preview.*'random'"):
        QpParameters(sign_policy="random")


@pytest.mark.parametrize(
    "build, field",
    [(lambda: QpParameters(continuity_weight=-1.0), "continuity_weight"),
     (lambda: AdvancedQp(slack_linear_weight=0.0), "slack_linear_weight"),
     (lambda: AdvancedQp(slack_quadratic_weight=float("nan")), "slack_quadratic_weight"),
     (lambda: QpParameters(margin=-0.1), "margin"),
     (lambda: AdvancedQp(task_slack_weight=float("inf")), "task_slack_weight"),
     (lambda: AdvancedQp(tolerance=0.0), "tolerance"),
     (lambda: QpParameters(time_limit_s=-1.0), "time_limit_s"),
     (lambda: QpParameters(preview=PreviewSettings(horizon=20.0)), "horizon"),
     (lambda: QpParameters(preview={"horizon": 1.0}), "preview")],
)
def test_bad_numbers_name_the_field(build, field):
    with pytest.raises(ParameterError) as refused:
        build()
    assert refused.value.field == field


def test_make_resolver_builds_the_qp_resolver():
    resolver = make_resolver("qp", QpParameters(backend="daqp"))
    assert isinstance(resolver, QpResolver) and resolver.name == "qp" and resolver.parameters.backend == "daqp"
    assert make_resolver("qp").parameters == QpParameters()
    with pytest.raises(TypeError):
        QpResolver({"backend": "osqp"})


def test_numeric_fields_become_plain_floats():
    """numpy scalars and ints are valid, and are stored as float: the closed form then runs on
    Python floats, and the details stay plain JSON."""
    p = QpParameters(margin=np.float64(0.02), continuity_weight=2, time_limit_s=np.float64(1e-2),
                     advanced=AdvancedQp(tolerance=np.float64(1e-8)))
    for value in (p.margin, p.continuity_weight, p.time_limit_s, p.advanced.tolerance, p.advanced.slack_linear_weight):
        assert type(value) is float
    assert p.continuity_weight == 2.0 and p.margin == pytest.approx(0.02)
    assert QpParameters().time_limit_s is None
