"""GET /healthz and /readyz."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class Health(BaseModel):
    status: Literal["ok"]
    modules: dict[str, str] = Field(description="Compiled modules imported, with their versions.")


class Readiness(BaseModel):
    status: Literal["ready", "not ready"]
    robots: list[str] = Field(description="Robot models loaded.")
    resolvers: dict[str, str] = Field(description="Per resolver: 'ok' or why it failed a tiny problem.")
