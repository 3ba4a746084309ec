"""The standard form of a slack QP stage, the form the generic backends take and the pieces fill.

    minimise 1/2 x^T P x + q^T x   s.t.   A x = b,   g_lo <= G x <= g_hi,   lb <= x <= ub,

x = [u; s; t], blocks present per stage (:class:`Layout`); :mod:`.problem` has what each block
means. The pieces (:mod:`.pieces`) write into a :class:`StandardQp` through its small API.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Stage(StrEnum):
    HARD = "hard"
    SLACK = "slack"
    RELAXED = "relaxed"

    @property
    def next(self) -> Stage | None:
        return _NEXT_STAGE[self]


_NEXT_STAGE = {Stage.HARD: Stage.SLACK, Stage.SLACK: Stage.RELAXED, Stage.RELAXED: None}


@dataclass(frozen=True)
class Layout:
    """Where each block of unknowns sits in x: u (n), then s (n) and t (m) when present."""

    n: int
    m: int
    stage: Stage

    @property
    def u(self) -> slice:
        return slice(0, self.n)

    @property
    def s(self) -> slice | None:
        return slice(self.n, 2 * self.n) if self.stage is not Stage.HARD else None

    @property
    def t(self) -> slice | None:
        return slice(2 * self.n, 2 * self.n + self.m) if self.stage is Stage.RELAXED else None

    @property
    def size(self) -> int:
        return self.n + (self.n if self.stage is not Stage.HARD else 0) + (self.m if self.stage is Stage.RELAXED else 0)


@dataclass
class StandardQp:
    """Dense standard form (see module docstring); infinite bounds are +-inf."""

    layout: Layout
    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    b: np.ndarray
    G: np.ndarray
    g_lo: np.ndarray
    g_hi: np.ndarray
    lb: np.ndarray
    ub: np.ndarray

    @classmethod
    def empty(cls, layout: Layout) -> StandardQp:
        size = layout.size
        return cls(
            layout=layout,
            P=np.zeros((size, size)),
            q=np.zeros(size),
            A=np.zeros((0, size)),
            b=np.zeros(0),
            G=np.zeros((0, size)),
            g_lo=np.zeros(0),
            g_hi=np.zeros(0),
            lb=np.full(size, -np.inf),
            ub=np.full(size, np.inf),
        )

    # -- what pieces call ------------------------------------------------------------------------
    def add_diagonal_cost(self, block: slice, weight: float, target: np.ndarray | float = 0.0) -> None:
        """Add 1/2 weight |x[block] - target|^2 (constants dropped)."""
        idx = np.arange(block.start, block.stop)
        self.P[idx, idx] += weight
        self.q[block] -= weight * np.asarray(target, dtype=float)

    def add_linear_cost(self, block: slice, weight: float) -> None:
        """Add weight * sum(x[block])."""
        self.q[block] += weight

    def add_equality(self, rows: np.ndarray, rhs: np.ndarray) -> None:
        self.A = np.vstack([self.A, rows])
        self.b = np.concatenate([self.b, rhs])

    def add_inequality(self, rows: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self.G = np.vstack([self.G, rows])
        self.g_lo = np.concatenate([self.g_lo, lower])
        self.g_hi = np.concatenate([self.g_hi, upper])

    def tighten_bounds(self, block: slice, lower: np.ndarray | float, upper: np.ndarray | float) -> None:
        self.lb[block] = np.maximum(self.lb[block], lower)
        self.ub[block] = np.minimum(self.ub[block], upper)

    # -- what tests and diagnostics read ----------------------------------------------------------
    def objective(self, x: np.ndarray) -> float:
        return float(0.5 * x @ self.P @ x + self.q @ x)
