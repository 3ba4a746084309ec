"""Execute runs of a plan in a worker process: the model and resolvers are built once per process.

An engine calls :func:`install` once per worker (a process pool initialiser, a Ray actor's
constructor) and :func:`execute` per batch of run indices; :func:`run_one` is the same work for
a caller that holds its own model. A run whose simulation raises becomes a result with ``error``
set and no summary, so one bad scenario cannot take the sweep down with it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from ..model import FreeFloatingModel
from ..resolvers import make_resolver
from ..simulation import simulate
from .plan import SweepPlan, Variant


class PlanWorker:
    """One process's workspace for a plan: its model, built once, and one resolver per variant."""

    def __init__(self, plan: SweepPlan):
        self.plan = plan
        self.model = FreeFloatingModel(plan.robot)
        self._resolvers: dict[Variant, Any] = {}

    def resolver(self, variant: Variant):
        try:
            return self._resolvers[variant]
        except KeyError:
            resolver = self._resolvers[variant] = make_resolver(variant.resolver, variant.parameters)
            return resolver

    def run_one(self, index: int) -> dict[str, Any]:
        """Run ``index``: the scenario that ran (``Scenario.to_dict`` layout), what it varied, the
        summary (or the error)."""
        run = self.plan.run(index, self.model)
        result: dict[str, Any] = {
            "run_index": run.index,
            "scenario_index": run.scenario_index,
            "label": run.variant.label,
            "resolver": run.variant.resolver,
            "varied": run.varied,
            "scenario": run.scenario.to_dict(),
            "summary": None,
            "error": None,
        }
        try:
            result["summary"] = simulate(self.model, run.scenario, self.resolver(run.variant)).summary
        except Exception as exc:  # a structured failure of this run, not of the sweep
            result["error"] = f"{type(exc).__name__}: {exc}"
        return result

    def execute(self, indices: Iterable[int]) -> list[dict[str, Any]]:
        return [self.run_one(int(i)) for i in indices]


_WORKER: PlanWorker | None = None


def install(plan: SweepPlan) -> None:
    """Build this process's :class:`PlanWorker` (a process pool's initialiser)."""
    global _WORKER
    _WORKER = PlanWorker(plan)


def execute(indices: Iterable[int]) -> list[dict[str, Any]]:
    """Run ``indices`` on this process's worker (installed first by :func:`install`)."""
    if _WORKER is None:
        raise RuntimeError("solvers.sweep.worker.install(plan) must run first in this process")
    return _WORKER.execute(indices)
