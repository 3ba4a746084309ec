"""One pass of the search: a beam over the commanded null-space rate, closed loop.

At every sample k = 0..N each candidate (a history of commands, carrying its own state: the
configuration its commands reached) is expanded into ``grid`` children, the commanded rates

    zeta_j = lo + j (hi - lo) / (grid - 1),   j = 0 .. grid - 1,

equally spaced across its window [lo, hi] (:mod:`.windows`: every joint within a_max h of the
previous command, the joint limits' box, the ramp-out bound; a single child zeta = 0 where the
window weight is 0 and the command is pinv's). Each child's running objective (:mod:`.objective`)
is its parent's plus this sample's terms; children whose zeta falls in the same cell of width
``cell`` x a_max h are merged, the lowest objective kept (a dynamic programme over zeta whose
states carry their own closed-loop history), and the ``beam_width`` best survive. Their
configurations advance exactly as the kinematic plant's (:mod:`solvers.simulation.plants.kinematic`):
the base follows by momentum conservation, q <- integrate(q, [J_bm theta_dot; theta_dot] h).

Ties are broken by the children's order (parents in rank order, zeta ascending), so a pass is
deterministic. The answer is the best candidate at the last sample, traced back to its commands
and to the planned answers u_k = p_k + z_k n_k (z_k = zeta_k / w_k) a follower replays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..simulation.runner import SimulationCancelled
from .objective import Prices, Terms, stage_terms
from .problem import PlanProblem
from ..parameters.planning import SearchSettings
from .states import StepStates, evaluate
from .windows import braked, windows


@dataclass(frozen=True)
class Candidates:
    """The candidates alive after a sample: configurations (B, nq), their last commands, torques
    and normals (B, n) and the running sums of the objective's terms."""

    configurations: np.ndarray
    commands: np.ndarray
    torques: np.ndarray
    normals: np.ndarray
    terms: Terms


@dataclass(frozen=True)
class Children:
    """Every child of one sample: zeta (B, G), commands and torques (B, G, n), this sample's
    terms (B, G) and the planned answers u (B, G, n; NaN where the weight is 0)."""

    zeta: np.ndarray
    commands: np.ndarray
    torques: np.ndarray
    terms: Terms
    answers: np.ndarray


@dataclass(frozen=True)
class PassResult:
    """The best plan of one pass: planned answers u (N+1, n; NaN where w = 0), commands (N+1, n),
    its objective's terms (scalars) and total, and the candidates evaluated."""

    prices: Prices
    answers: np.ndarray
    commands: np.ndarray
    terms: Terms
    objective: float
    evaluations: int


def search_pass(problem: PlanProblem, settings: SearchSettings, prices: Prices,
                should_stop: Callable[[], bool] | None = None,
                progress: Callable[[float], None] | None = None) -> PassResult:
    """The beam of the module docstring over the whole run of ``problem`` at ``prices``.

    Raises :class:`solvers.simulation.SimulationCancelled` when ``should_stop()`` turns true.
    """
    model = problem.model
    n = model.dof
    alive = Candidates(problem.start[None, :].copy(), np.zeros((1, n)), np.zeros((1, n)), np.zeros((1, n)),
                       Terms.zeros(1))
    history, evaluations = [], 0
    for k in range(problem.samples):
        if should_stop is not None and should_stop():
            raise SimulationCancelled(k, problem.samples - 1)
        states = evaluate(problem, k, alive.configurations, alive.normals, alive.commands)
        evaluations += alive.commands.shape[0]
        children = _expand(problem, settings, k, alive, states, prices.peak)
        keep = _select(problem, settings, alive, children, prices)
        grid = children.zeta.shape[1]
        parents, picks = keep // grid, keep % grid
        history.append((parents, children.answers[parents, picks], children.commands[parents, picks]))
        alive = _advance(problem, alive, states, children, parents, picks)
        if progress is not None and k % 20 == 0:
            progress(k / problem.samples)
    answers, commands = _trace(history)
    total = float(alive.terms.total(prices)[0])
    return PassResult(prices, answers, commands, alive.terms.take(0), total, evaluations)


def _expand(problem: PlanProblem, settings: SearchSettings, k: int, alive: Candidates, states: StepStates,
            peak: float) -> Children:
    """The children of every candidate at sample k (module docstring); ``peak``: the peak bound, N m."""
    weight, reach = float(problem.weights[k]), problem.reach
    count = alive.commands.shape[0]
    if weight <= 0.0:
        zeta = np.zeros((count, 1))
        change = np.abs(states.particular - alive.commands).max(axis=1)
        bad = (change > reach * (1.0 + 1e-9)) | (states.particular < states.lower).any(axis=1) \
            | (states.particular > states.upper).any(axis=1)
    else:
        window = windows(states.normal, states.particular, alive.commands, states.lower, states.upper, weight, reach)
        lo, hi = braked(window, problem.brake(k, np.maximum(window.box_hi, 0.0)),
                        problem.brake(k, np.maximum(-window.box_lo, 0.0)))
        zeta = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, settings.grid)[None, :]
        bad = ~(window.slewed & window.feasible)
    bad = bad | states.damped
    commands = states.particular[:, None, :] + zeta[:, :, None] * states.normal[:, None, :]
    coefficients = states.torque  # tau(zeta) = T0 + zeta T1 + zeta^2 T2 (.states)
    torques = coefficients[:, None, 0, :] + zeta[:, :, None] * coefficients[:, None, 1, :] \
        + (zeta * zeta)[:, :, None] * coefficients[:, None, 2, :]
    torques = np.where(np.isfinite(torques), torques, 0.0)  # a broken state ranks by F alone
    terms = stage_terms(commands, torques, alive.torques, problem.floors, problem.speed_limits,
                        peak, bool(problem.inside[k]), bool(problem.steps_inside[k]), bad)
    if weight > 0.0:
        answers = states.particular[:, None, :] + (zeta / weight)[:, :, None] * states.normal[:, None, :]
    else:
        answers = np.full(commands.shape, np.nan)
    return Children(zeta, commands, torques, terms, answers)


def _select(problem: PlanProblem, settings: SearchSettings, alive: Candidates, children: Children,
            prices: Prices) -> np.ndarray:
    """The flat indices (parent x grid + j) of the children kept, best first (module docstring)."""
    count, grid = children.zeta.shape
    totals = (alive.terms.total(prices)[:, None] + children.terms.total(prices)).ravel()
    totals = np.where(np.isnan(totals), np.inf, totals)  # a broken state ranks last
    zeta = children.zeta.ravel()
    order = np.arange(totals.size)
    if settings.cell > 0.0:
        key = np.floor(zeta / (settings.cell * problem.reach) + 0.5).astype(np.int64)
    else:  # no merging: only identical children of one parent are one
        key = np.unique(np.stack([order // grid, zeta]), axis=1, return_inverse=True)[1].ravel()
    ranked = np.lexsort((order, totals, key))
    first = np.ones(ranked.size, dtype=bool)
    first[1:] = key[ranked[1:]] != key[ranked[:-1]]
    kept = ranked[first]
    kept = kept[np.lexsort((kept, totals[kept]))]
    return kept[:settings.beam_width]


def _advance(problem: PlanProblem, alive: Candidates, states: StepStates, children: Children, parents: np.ndarray,
             picks: np.ndarray) -> Candidates:
    """The kept children as the candidates of the next sample: each parent's configuration moved
    over one period by the child's command (the kinematic plant's integration)."""
    model, h = problem.model.model, problem.period
    commands = children.commands[parents, picks]
    configurations = np.empty((parents.size, alive.configurations.shape[1]))
    velocity = np.empty(model.nv)
    for i, (parent, command) in enumerate(zip(parents.tolist(), commands)):
        velocity[:6] = states.base_jacobian[parent] @ command
        velocity[6:] = command
        configurations[i] = pin.integrate(model, alive.configurations[parent], velocity * h)
    step = children.terms.take((parents, picks))
    running = alive.terms.take(parents)
    terms = Terms(running.band + step.band, running.variation + step.variation, running.excess + step.excess,
                  running.speed + step.speed, running.infeasible + step.infeasible)
    return Candidates(configurations, commands, children.torques[parents, picks], states.normal[parents], terms)


def _trace(history) -> tuple[np.ndarray, np.ndarray]:
    """The planned answers and commands (N+1, n) of the best candidate at the last sample."""
    answers, commands, index = [], [], 0
    for parents, step_answers, step_commands in reversed(history):
        answers.append(step_answers[index])
        commands.append(step_commands[index])
        index = int(parents[index])
    return np.array(answers[::-1]), np.array(commands[::-1])
