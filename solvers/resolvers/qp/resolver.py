"""The slack QP resolver: signs, staged solve, fallback chain, verification, diagnostics.

The paper's case first (the null-space lanes of :mod:`.lanes`: ``nullspace`` the first backend, a
1-D kernel, J* not damped): the checked answer straight from the task, in closed form; anything
they cannot answer goes to the general path from the start. Both read the call's
:class:`.constraints.QpConstraints`, built once.

The general path, for one task: choose the floor sides sigma (:mod:`.signs`), build the scaled :class:`SlackQp`, and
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

from ...limits import feasible_task_scale, held_at_bounds
from ...parameters.notes import Note
from ...parameters.qp import QpDetails, QpFallback, QpParameters
from ..base import FLOOR_TOLERANCE, Resolution, Status, VelocityTask
from . import backends
from .answers import floor_slack_note, limit_notes
from .backends import QpSolution, SolverSettings
from .backends.nullspace import first_feasible_stage, solve_nullspace
from .constraints import QpConstraints
from .lanes import NullSpaceLanes
from .preview import PathPreview
from .problem import SlackQp, Stage
from .verify import RESIDUAL_TOLERANCE, violations


@dataclass(slots=True)
class _Accepted:
    backend: str
    stage: Stage
    solution: QpSolution
    iterations: int
    dq: np.ndarray
    slack: np.ndarray
    task_slack: np.ndarray | None
    objective: float  # the slack QP's objective in scaled units (problem.objective)


class QpResolver:
    """theta_dot from the slack QP (see :mod:`.problem` for the maths)."""

    name = "qp"

    def __init__(self, parameters: QpParameters | None = None):
        if parameters is not None and not isinstance(parameters, QpParameters):
            raise TypeError(f"QpResolver expects QpParameters, got {type(parameters).__name__}")
        self.parameters = parameters = parameters or QpParameters()
        self.chain = backends.chain_of(parameters)  # raises UnknownBackendError for a backend not installed
        self.settings = SolverSettings(parameters.advanced.tolerance, parameters.time_limit_s, parameters.solver)
        # the lanes answer as the null-space backend does, so only while it is the first backend
        self.lanes = NullSpaceLanes(parameters) if self.chain[0] == "nullspace" else None

    def path_preview(self) -> PathPreview | None:
        """A fresh look-ahead state for one run of tasks (the simulator asks for one per run), or
        None when this configuration does not preview (sign_policy other than ``preview``)."""
        if self.parameters.sign_policy != "preview":
            return None
        return PathPreview(self.parameters.preview.horizon, self.parameters.preview.step)

    def resolve(self, task: VelocityTask) -> Resolution:
        if task.preview is not None and task.pinv.null_vector is not None:
            # every call of a previewed sequence is seen, whichever path answers it
            task.preview.observe(task.pinv.null_vector, task.particular, task.period or 0.0)
        answer = self._resolve(task)
        if answer is not None:
            return answer
        # The task is infeasible within the joint limits: follow the same twist more slowly, at
        # the largest speed the limits allow (solvers.limits.feasible_task_scale), rather than
        # relax the equality (a least-squares miss of a twist that is far out of reach is a badly
        # scaled problem the generic backends spend their whole time limit on).
        lower, upper = QpConstraints.for_task(task, self.parameters).box()
        scale = feasible_task_scale(task.particular, task.pinv.null_basis, lower, upper) * _SCALE_BACKOFF
        slower = VelocityTask(task.jacobian, scale * task.twist, task.dq_now, task.stribeck_velocity, task.period,
                              task.bounds)
        resolution = self._resolve(slower, scaled=True)
        resolution.limit_scale = scale
        resolution.notes.append(Note("twist_scaled", f"twist infeasible within the joint limits: followed {scale:.3g}x "
                                     "as fast (same direction)"))
        return resolution

    def _resolve(self, task: VelocityTask, scaled: bool = False) -> Resolution | None:
        """The answer for ``task``; None when the task is infeasible within its joint limits (J
        not damped) and ``scaled`` is false: the caller then scales the twist down first."""
        fallbacks: list[QpFallback] = []
        chain = self.chain
        constraints = QpConstraints.for_task(task, self.parameters)
        if self.lanes is not None and backends.BACKENDS.get("nullspace") is solve_nullspace:
            # (replacing BACKENDS["nullspace"], fault injection, turns the lanes off)
            limit = self.settings.time_limit_s
            start = 0.0 if limit is None else time.perf_counter()
            answer = self.lanes.answer(task, constraints)
            if answer is not None:
                late = None if limit is None else self._over_time(time.perf_counter() - start)
                if late is None:
                    return answer
                fallbacks.append(QpFallback("nullspace", late))
                chain = chain[1:]
        problem = SlackQp.from_task(task, self.parameters, constraints)
        feasibility: list[bool | None] = []  # computed on first need, shared by the backends
        if not scaled and constraints.limited and not task.pinv.damped:
            try:
                feasibility.append(first_feasible_stage(problem))
            except Exception:  # noqa: BLE001 - undecided: the backends' own detection decides
                feasibility.append(None)
            if feasibility[0] is Stage.RELAXED:
                return None
        for name in chain:
            outcome = self._attempt(name, problem, feasibility)
            if isinstance(outcome, _Accepted):
                return self._answer(problem, outcome, fallbacks)
            fallbacks.append(QpFallback(name, outcome))
        return self._pinv_answer(problem, fallbacks)

    def _over_time(self, elapsed: float) -> str | None:
        """Why an answer that took ``elapsed`` seconds is rejected, or None if it is in time."""
        limit = self.settings.time_limit_s
        if limit is not None and elapsed > limit:
            return f"took {elapsed * 1e3:.3g} ms > time limit {limit * 1e3:.3g} ms"
        return None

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
            return "not installed"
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
    def _answer(self, problem: SlackQp, accepted: _Accepted, fallbacks) -> Resolution:
        notes = []
        if fallbacks:
            notes.append(Note("fallback", "fallback: " + "; ".join(f"{f.backend}: {f.reason}" for f in fallbacks)))
        slack = accepted.slack.tolist()
        active = [i for i, value in enumerate(slack) if value > 0.0]
        if active:
            notes.append(floor_slack_note(active))
        if accepted.stage is Stage.RELAXED:
            notes.append(Note("task_equality_relaxed", "task equality relaxed (near-singular J*): least-squares task error"))
        signs = _sign_list(problem)
        task = problem.task
        held = () if task.bounds is None else held_at_bounds(accepted.dq, task.bounds, FLOOR_TOLERANCE * problem.scale)[0]
        limited = limit_notes(task, held, signs, problem.floor * problem.scale, notes)
        details = QpDetails(
            backend=accepted.backend, solver_status=accepted.solution.status, iterations=accepted.iterations,
            stage=str(accepted.stage), slack=slack, signs=signs, objective=accepted.objective,
            floor=problem.floor * problem.scale, fallbacks=fallbacks, task_slack_norm=_norm(accepted.task_slack),
        )
        return Resolution(dq=accepted.dq, status=Status.DEGRADED if notes else Status.OK, details=details, notes=notes,
                          limited=limited)

    def _pinv_answer(self, problem: SlackQp, fallbacks) -> Resolution:
        """Last resort: J^+ x_dot; floors are not enforced, their shortfall is reported as slack."""
        task = problem.task
        dq = task.particular  # a fresh array of this call's task: nothing else holds or changes it
        finite = bool(np.all(np.isfinite(dq)))
        residual = float(np.linalg.norm(task.jacobian @ dq - task.twist)) if finite else float("inf")
        slack = np.maximum(problem.floor * problem.scale - problem.signs * dq, 0.0) if finite else np.zeros(problem.n)
        notes = [Note("all_backends_failed", "every QP backend failed; answered with pinv: "
                      + "; ".join(f"{f.backend}: {f.reason}" for f in fallbacks))]
        if task.pinv.damped:  # resolve() adds its damping note only to an ``ok`` answer
            notes.append(Note("near_singular", f"near-singular Jacobian: damped pseudo-inverse "
                              f"(mu={task.pinv.damping:.3g}), task residual {residual:.3g}"))
        objective = problem.objective(dq / problem.scale, slack / problem.scale) if finite else 0.0
        details = QpDetails(
            backend="pinv", solver_status="pinv", iterations=0, stage="pinv", slack=slack.tolist(),
            signs=_sign_list(problem), objective=objective, floor=problem.floor * problem.scale, fallbacks=fallbacks,
            verified=finite and residual <= RESIDUAL_TOLERANCE,
        )
        if not finite:
            return Resolution(dq=None, status=Status.FAILED, details=details, notes=notes)
        return Resolution(dq=dq, status=Status.DEGRADED, details=details, notes=notes)


def _sign_list(problem: SlackQp) -> list[int]:
    return [1 if v > 0 else -1 for v in problem.signs.tolist()]


def _norm(vector: np.ndarray | None) -> float:
    return 0.0 if vector is None else float(np.linalg.norm(vector))


#: the twist is scaled to this fraction of the largest feasible one, so that the scaled task's
#: feasible set within the limits is not a single point (rounding would then call it infeasible)
_SCALE_BACKOFF = 1.0 - 1e-6


def readiness_variants() -> dict[str, QpParameters]:
    """One variant per installed QP backend, fallbacks disabled: the named backend itself must
    answer (the readiness probe's list, :meth:`solvers.parameters.ResolverSpec.readiness_variants`)."""
    return {f"qp/{backend}": QpParameters(backend=backend, fallbacks=()) for backend in backends.BACKENDS}
