"""The baseline's parameters: none (theta_dot = J^+ x_dot, eq. 8 with k_m = 0)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PinvParameters:
    """The baseline has no parameters."""
