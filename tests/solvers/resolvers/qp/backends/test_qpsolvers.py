"""The ``qpsolvers`` backend: any solver qpsolvers has installed, checked against the closed form.

The states are the paper's: every optimised step of the section-4 manoeuvre (``Scenario()``), as
the simulator hands them to the resolver.
"""

import numpy as np
import pytest

from solvers.resolvers import Status, make_resolver
from solvers.resolvers.qp import QpParameters, QpResolver, UnknownBackendError
from solvers.resolvers.qp.backends import chain_of
from solvers.resolvers.qp.backends.qpsolvers_ import available_solvers
from solvers.simulation import Scenario, simulate

AGREEMENT = 1e-6  # rad/s


class Recording:
    """A resolver that keeps every task it is given and answers with ``inner``."""

    name = "qp"

    def __init__(self, inner):
        self.inner, self.tasks = inner, []

    def resolve(self, task):
        self.tasks.append(task)
        return self.inner.resolve(task)


@pytest.fixture(scope="module")
def paper_tasks(paper_model):
    recording = Recording(make_resolver("qp"))
    simulate(paper_model, Scenario(window_blend=0.0), recording)  # the paper's switch at t1 and t2
    assert len(recording.tasks) > 300  # [3, 37] s at 0.1 s
    return recording.tasks


@pytest.mark.parametrize("solver", ["daqp", "osqp", "proxqp"])
def test_qpsolvers_agrees_with_the_closed_form_on_the_paper_states(paper_tasks, solver):
    assert solver in available_solvers()
    closed_form = QpResolver(QpParameters.keep_signs(backend="nullspace", fallbacks=()))
    generic = QpResolver(QpParameters.keep_signs(backend="qpsolvers", solver=solver, fallbacks=()))
    stages = set()
    for task in paper_tasks:
        expected, answer = closed_form.resolve(task), generic.resolve(task)
        assert expected.details.backend == "nullspace"
        assert answer.details.backend == "qpsolvers", answer.notes  # no fallback: the solver answered
        assert answer.details.stage == expected.details.stage
        np.testing.assert_allclose(answer.dq, expected.dq, atol=AGREEMENT, rtol=0)
        stages.add(answer.details.stage)
    assert stages >= {"hard"}, stages


def test_default_solver_is_an_installed_one(paper_tasks):
    answer = QpResolver(QpParameters.keep_signs(backend="qpsolvers", fallbacks=())).resolve(paper_tasks[0])
    assert answer.status in (Status.OK, Status.DEGRADED) and answer.details.backend == "qpsolvers"
    assert answer.details.solver_status.split(":")[0] in available_solvers()


def test_unknown_or_uninstalled_solver_names_the_field():
    with pytest.raises(UnknownBackendError, match=r"QpParameters\.solver.*'gurobi'.*installed: ") as caught:
        QpResolver(QpParameters.keep_signs(backend="qpsolvers", solver="gurobi"))
    assert caught.value.field == "solver"
    with pytest.raises(ValueError, match=r"QpParameters\.solver: only the 'qpsolvers' backend") as caught:
        QpParameters.keep_signs(solver="osqp")
    assert caught.value.field == "solver"


def test_qpsolvers_is_not_in_the_default_chain_but_may_be_named():
    assert "qpsolvers" not in chain_of(QpParameters.keep_signs())
    assert chain_of(QpParameters.keep_signs(backend="daqp", fallbacks=("qpsolvers",))) == ("daqp", "qpsolvers")
