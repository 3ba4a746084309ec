"""The slack QP resolver: signs, staged solve, fallback chain, verification, diagnostics.

For one task: choose the floor sides sigma (:mod:`.signs`), build the scaled :class:`SlackQp`, and
try each backend of ``parameters.chain`` in turn. A backend runs the stages hard -> slack ->
relaxed, moving on only when a stage is infeasible (J* near-singular starts at relaxed).

Which stage is the first feasible one is decided exactly, once, in the reduced coordinates of
the null space (interval intersections for the paper's 1-D null space, see
:func:`.backends.nullspace.first_feasible_stage`), not by each generic solver's infeasibility
detection: ProxQP's certificate is unreliable on thin feasible sets (measured: "primal
infeasible" on 3 of 32 tasks with a known zero-slack solution, even at eps_primal_inf = 1e-12)
and slow on infeasible ones, and a false certificate would silently break the exact-penalty
property. A backend that claims that stage infeasible is rejected; if the decision cannot be made
(an error) the backends' own detection is used. The decision calls the null-space code directly,
not through ``BACKENDS``, so a fault injected there does not change it.

Each answer is verified (:mod:`.verify`); an exception, a non-solved status, an unverified
answer or an over-time answer rejects the backend and the next one is tried. The chain ends at
pinv (J^+ x_dot, floors not enforced), ``degraded``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..base import Resolution, Status, VelocityTask
from . import backends
from .backends import QpSolution, SolverSettings
from .backends.nullspace import first_feasible_stage, solve_line_staged, solve_nullspace
from .parameters import QpParameters
from .problem import SlackQp, Stage
from .verify import FLOOR_TOLERANCE, RESIDUAL_TOLERANCE, violations


@dataclass(slots=True)
class _Accepted:
    backend: str
    stage: Stage
    solution: QpSolution
    iterations: int
    dq: np.ndarray
    slack: np.ndarray
    task_slack: np.ndarray | None
    objective: float  # the objective in scaled units (problem.objective)


class QpResolver:
    """theta_dot from the slack QP of issue 2 (see :mod:`.problem` for the maths)."""

    name = "qp"

    def __init__(self, parameters: QpParameters | None = None):
        if parameters is not None and not isinstance(parameters, QpParameters):
            raise TypeError(f"QpResolver expects QpParameters, got {type(parameters).__name__}")
        self.parameters = parameters or QpParameters()
        self.settings = SolverSettings(self.parameters.tolerance, self.parameters.time_limit_s)
        self.chain = self.parameters.chain
        self._fast = self.chain[0] == "nullspace"

    def resolve(self, task: VelocityTask) -> Resolution:
        problem = SlackQp.from_task(task, self.parameters)
        fallbacks: list[dict[str, str]] = []
        chain = self.chain
        if self._fast and backends.BACKENDS.get("nullspace") is solve_nullspace:
            start = time.perf_counter()
            accepted = self._fast_lane(problem)
            if accepted is not None:
                late = self._over_time(time.perf_counter() - start)
                if late is None:
                    return self._answer(problem, accepted, fallbacks)
                fallbacks.append({"backend": "nullspace", "reason": late})
                chain = chain[1:]
        feasibility: list[bool | None] = []  # computed on first need, shared by the backends
        for name in chain:
            outcome = self._attempt(name, problem, feasibility)
            if isinstance(outcome, _Accepted):
                return self._answer(problem, outcome, fallbacks)
            fallbacks.append({"backend": name, "reason": outcome})
        return self._pinv_answer(problem, fallbacks)

    def _over_time(self, elapsed: float) -> str | None:
        """Why an answer that took ``elapsed`` seconds is rejected, or None if it is in time."""
        limit = self.settings.time_limit_s
        if limit is not None and elapsed > limit:
            return f"took {elapsed * 1e3:.3g} ms > time limit {limit * 1e3:.3g} ms"
        return None

    # -- the fast lane -------------------------------------------------------------------------
    @staticmethod
    def _fast_lane(problem: SlackQp) -> _Accepted | None:
        """The paper's case (1-D kernel, null-space backend first): both stages in one call.

        The same closed forms and the same verification as the general path, minus its per-stage
        bookkeeping (about half of the resolver's time, docs/qp.md). Anything unusual (damped J,
        another kernel size, relaxed stage needed, a failed check) returns None and the general
        path runs from the start, so fallbacks and reasons are reported as usual; an answer over
        ``time_limit_s`` is rejected like the general path's. Replacing ``BACKENDS["nullspace"]``
        (fault injection) turns the lane off.
        """
        outcome = solve_line_staged(problem)
        if outcome is None:
            return None
        stage, u, s = outcome
        scale = problem.scale
        dq = u * scale
        slack = np.zeros(problem.n) if s is None else s * scale
        if violations(problem, stage, dq, slack):
            return None
        if s is not None:  # as in the general path: slack below the floor tolerance is rounding
            s = np.where(s > FLOOR_TOLERANCE, s, 0.0)
            slack = s * scale
        solution = QpSolution(found=True, x=None, status="closed_form")
        return _Accepted("nullspace", stage, solution, 0, dq, slack, None, problem.objective(u, s))

    # -- one backend, all its stages ------------------------------------------------------------
    @staticmethod
    def _first_stage(name: str, problem: SlackQp, feasibility: list) -> tuple[Stage, Stage | None]:
        """Where backend ``name`` starts, and the first feasible stage when it is known."""
        if problem.task.pinv.damped:
            return Stage.RELAXED, Stage.RELAXED
        if name == "nullspace":  # its own stages are the exact feasibility test
            return Stage.HARD, None
        if not feasibility:
            try:
                feasibility.append(first_feasible_stage(problem))
            except Exception:  # noqa: BLE001 - undecided: the backends' own detection decides
                feasibility.append(None)
        known = feasibility[0]
        return (Stage.HARD if known is None else known), known

    def _attempt(self, name: str, problem: SlackQp, feasibility: list) -> _Accepted | str:
        """The verified answer of backend ``name``, or why it was rejected."""
        backend = backends.BACKENDS.get(name)
        if backend is None:
            return "not registered"
        # No generic solver gets NaN/inf data: it could poison a persistent solver object. (The
        # closed form just propagates NaN, and verification rejects it.)
        if name != "nullspace" and not problem.finite():
            return "non-finite problem data (J, x_dot, dq_now or J^+ x_dot)"
        stage, known = self._first_stage(name, problem, feasibility)
        start = time.perf_counter()
        iterations = 0
        while True:
            try:
                solution = backend(problem, stage, self.settings)
            except Exception as exc:  # noqa: BLE001 - an injected or real solver fault must not escape
                return f"{stage} stage raised {type(exc).__name__}: {exc}"
            if not isinstance(solution, QpSolution):
                return f"{stage} stage returned {type(solution).__name__}, not a QpSolution"
            iterations += int(solution.iterations)
            if solution.found:
                break
            if solution.infeasible and stage is known:
                return f"{stage} stage falsely reported infeasible ({solution.status}): it has a solution"
            if solution.infeasible and stage.next is not None:
                stage = stage.next
                continue
            return f"{stage} stage: {solution.status}"
        late = self._over_time(time.perf_counter() - start)
        if late is not None:
            return late
        n, scale = problem.n, problem.scale
        size = problem.layout_size(stage)
        x = solution.x if isinstance(solution.x, np.ndarray) else np.asarray(solution.x, dtype=float)
        if x.shape != (size,):
            return f"{stage} stage: solution has shape {x.shape}, expected ({size},)"
        u = x[:n]
        dq = u * scale
        hard = stage is Stage.HARD
        slack = np.zeros(n) if hard else x[n:2 * n] * scale
        reasons = violations(problem, stage, dq, slack)
        if reasons:
            return f"{stage} stage answer failed verification: {'; '.join(reasons)}"
        s = None
        if not hard:  # slack below the floor tolerance is rounding, not active slack
            s = x[n:2 * n]
            s = np.where(s > FLOOR_TOLERANCE, s, 0.0)
            slack = s * scale
        t = x[2 * n:] if stage is Stage.RELAXED else None
        task_slack = None if t is None else t * scale
        objective = problem.objective(u, s, t)
        return _Accepted(name, stage, solution, iterations, dq, slack, task_slack, objective)

    # -- answers ------------------------------------------------------------------------------
    def _details(self, problem: SlackQp, backend: str, status: str, iterations: int, objective: float, slack,
                 task_slack, stage: str, fallbacks, verified: bool) -> dict:
        return {
            "backend": backend,
            "solver_status": status,
            "iterations": iterations,
            "stage": stage,
            "slack": slack if isinstance(slack, list) else slack.tolist(),
            "signs": [1 if v > 0 else -1 for v in problem.signs.tolist()],
            "objective": objective,
            "fallbacks": fallbacks,
            "verified": verified,
            "floor": problem.floor * problem.scale,
            "task_slack_norm": 0.0 if task_slack is None else float(np.linalg.norm(task_slack)),
        }

    def _answer(self, problem: SlackQp, accepted: _Accepted, fallbacks) -> Resolution:
        notes = []
        if fallbacks:
            notes.append("fallback: " + "; ".join(f"{f['backend']}: {f['reason']}" for f in fallbacks))
        slack = accepted.slack.tolist()
        active = [i for i, value in enumerate(slack) if value > 0.0]
        if active:
            notes.append(f"floor slack active at joints {active}")
        if accepted.stage is Stage.RELAXED:
            notes.append("task equality relaxed (near-singular J* or infeasible with dq_max)")
        details = self._details(
            problem, accepted.backend, accepted.solution.status, accepted.iterations, accepted.objective, slack,
            accepted.task_slack, str(accepted.stage), fallbacks, True,
        )
        return Resolution(dq=accepted.dq, status=Status.DEGRADED if notes else Status.OK, details=details, notes=notes)

    def _pinv_answer(self, problem: SlackQp, fallbacks) -> Resolution:
        """Last resort: J^+ x_dot; floors are not enforced, their shortfall is reported as slack."""
        task = problem.task
        dq = task.particular.copy()
        finite = bool(np.all(np.isfinite(dq)))
        residual = float(np.linalg.norm(task.jacobian @ dq - task.twist)) if finite else float("inf")
        slack = np.maximum(problem.floor * problem.scale - problem.signs * dq, 0.0) if finite else np.zeros(problem.n)
        notes = ["every QP backend failed; answered with pinv: " + "; ".join(f"{f['backend']}: {f['reason']}" for f in fallbacks)]
        objective = problem.objective(dq / problem.scale, slack / problem.scale) if finite else 0.0
        details = self._details(
            problem, "pinv", "pinv", 0, objective, slack, None, "pinv", fallbacks,
            finite and (residual <= RESIDUAL_TOLERANCE or task.pinv.damped),
        )
        if not finite:
            return Resolution(dq=None, status=Status.FAILED, details=details, notes=notes)
        return Resolution(dq=dq, status=Status.DEGRADED, details=details, notes=notes)
