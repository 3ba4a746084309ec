"""Service configuration from ``STRIBECK_*`` environment variables (pydantic-settings).

Every setting has a default that serves the paper's robot on 127.0.0.1:8000 with no configuration.
``stribeck serve`` flags are written into the same variables before uvicorn starts, so worker
processes read one configuration.
"""

from __future__ import annotations

import os
from typing import Annotated

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from solvers.parameters.planning import MAX_EVALUATIONS


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="STRIBECK_", extra="ignore")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    workers: int = Field(1, ge=1, le=64)
    log_level: str = Field("warning", description="uvicorn log level; info would log every request.")
    access_log: bool = False

    api_key: SecretStr | None = Field(
        None, description="When set, every /v1 route needs it (Authorization: Bearer or X-API-Key)."
    )
    api_keys: Annotated[list[SecretStr], NoDecode] = Field(
        default_factory=list,
        description="More API keys (comma-separated), one per client: each gets its own rate-limit bucket.",
    )
    cors_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Comma-separated allowed origins; empty: CORS off."
    )

    robot_files: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Extra robot TOML files (comma-separated) loaded at start-up."
    )

    max_body_bytes: int = Field(1 << 20, ge=1024, description="Request body limit; larger bodies get 413.")
    max_jobs: int = Field(
        2, ge=1, le=256,
        description="CPU-heavy work (batch, simulate, compare; requests and queued jobs together) at once.",
    )
    retry_after_seconds: int = Field(1, ge=1, description="Retry-After sent with 429/503.")
    job_timeout_seconds: float = Field(
        120.0, gt=0, description="Wall-time limit of one synchronous simulate/compare (queued jobs have none)."
    )
    resolve_qp_time_limit_seconds: float | None = Field(
        0.02, gt=0, le=1.0,
        description="QP time limit on /v1/resolve and batch when a request sets none (resolve runs on the event loop).",
    )
    max_simulation_steps: int = Field(200_000, ge=1, description="Largest duration / control_period.")
    max_series_points: int = Field(
        20_000, ge=2,
        description="Largest ?max_points of /v1/simulate: 20,000 samples are ~30 MB of JSON, ~290 MB peak to build.",
    )
    max_compare_resolvers: int = Field(8, ge=1)
    max_queued_jobs: int = Field(
        16, ge=1, le=100_000,
        description="Queued jobs waiting to run, per lane (simulate and compare jobs; sweeps); one more gets 429 + Retry-After.",
    )
    switch_interval_seconds: float = Field(
        5e-4, gt=0, le=0.1,
        description="Python's GIL switch interval: how long a job thread may hold the GIL before a resolve gets it.",
    )
    data_dir: str = Field(
        "~/.local/share/stribeck",
        description="Where jobs (sweeps, queued simulations and compares) are kept with their results (SQLite, jobs.sqlite); "
        "created on the first job.",
    )
    max_sweep_runs: int = Field(20_000, ge=1, description="Most runs (scenarios x variants) one sweep may have.")
    max_plan_evaluations: int = Field(
        MAX_EVALUATIONS, ge=1, le=MAX_EVALUATIONS,
        description="Most candidate evaluations (beam width x control steps x passes) of one plan: /v1/plan and the "
        "plan each simulate/compare/sweep run with the qp's 'plan' sign policy makes (~30 us each here; 3e6 is "
        "the planner's own cap).",
    )
    max_sweep_control_steps: int = Field(
        20_000_000, ge=1, description="Most control steps over all runs of one sweep (the physics work, e.g. 50,000 runs of 400 steps).",
    )
    max_running_sweeps: int = Field(1, ge=1, le=16, description="Sweeps run at once; more wait queued.")
    sweep_workers: int | None = Field(
        None, ge=1, le=256, description="Worker processes of one sweep; default one fewer than the cores (at least 1).",
    )
    sweep_worker_niceness: int = Field(5, ge=0, le=19, description="CPU niceness of sweep workers, so resolves go first.")
    sweep_engines: Annotated[list[str], NoDecode] = Field(
        default_factory=lambda: ["local", "ray"],
        description="Engines sweeps may use (comma-separated): 'local' and/or 'ray' (a local Ray instance is started "
        "per sweep unless ray_address or RAY_ADDRESS names a cluster).",
    )
    ray_address: str | None = Field(None, description="Ray cluster of the 'ray' engine; default RAY_ADDRESS, else a local Ray.")
    shutdown_grace_seconds: float = Field(30.0, ge=0, description="uvicorn graceful-shutdown timeout.")
    job_heartbeat_grace_seconds: float = Field(
        30.0, ge=10, le=3600,
        description="A running job whose server wrote no heartbeat for this long (it writes one every 5 s) is "
        "recovered by another: queued again, or cancelled when it was cancelled.",
    )
    max_sweep_validations: int = Field(
        1, ge=1, le=64,
        description="Sweep specs checked point by point at once (their own threads); one more POST /v1/sweeps gets 429.",
    )
    public_base_url: str | None = Field(
        None, description="Scheme, host and port that clients reach the server at, for the links of job and sweep "
        "statuses (e.g. https://stribeck.example); unset: links relative to the server's root.",
    )

    request_timeout_seconds: float = Field(
        10.0, gt=0, le=3600,
        description="A request (headers and body) not received completely this long after its first byte gets 408.",
    )
    keep_alive_timeout_seconds: int = Field(5, ge=1, description="Idle keep-alive connections are closed after this.")
    max_header_bytes: int = Field(
        65536, ge=1024, le=16 << 20,
        description="Request line and headers of one request, bytes counted as they arrive; more gets 431.",
    )
    max_header_count: int = Field(100, ge=8, le=10_000, description="Header fields of one request; more gets 431.")
    max_connections: int = Field(
        1024, ge=1, le=1_000_000,
        description="Open connections per worker; a connection above it gets 503 + Retry-After on its first request.",
    )
    max_requests_in_flight: int = Field(
        128, ge=1, description="Requests received and not yet answered, per worker; one more gets 503 + Retry-After.",
    )
    max_streams: int = Field(
        64, ge=1, le=100_000,
        description="Open /v1/stream sessions per worker; one more upgrade gets 503 + Retry-After.",
    )
    stream_idle_seconds: float = Field(
        60.0, gt=0, le=86_400, description="A /v1/stream session with no frame for this long is closed (code 1001).",
    )
    rate_limit_per_second: float | None = Field(
        None, gt=0, description="Per-API-key token bucket refill rate (requests/s); unset: no rate limit.",
    )
    rate_limit_burst: int = Field(20, ge=1, description="Per-API-key token bucket size (requests at once).")

    @field_validator("api_keys", "cors_origins", "robot_files", "sweep_engines", mode="before")
    @classmethod
    def _comma_separated(cls, value):
        if isinstance(value, str):
            return [item.strip() for item in value.split(",") if item.strip()]
        return value

    @model_validator(mode="after")
    def _rate_limit_needs_a_key(self):
        if self.rate_limit_per_second is not None and not self.api_key_values():
            raise ValueError("rate_limit_per_second is per API key: set STRIBECK_API_KEY or STRIBECK_API_KEYS too")
        return self

    def api_key_values(self) -> list[str]:
        """Every configured key, STRIBECK_API_KEY first; empty ones are no key."""
        keys = [self.api_key] if self.api_key is not None else []
        return [value for key in (*keys, *self.api_keys) if (value := key.get_secret_value())]

    @field_validator("public_base_url")
    @classmethod
    def _base_url(cls, value: str | None) -> str | None:
        if value is None or value == "":
            return None
        if not value.startswith(("http://", "https://")) or "?" in value or "#" in value:
            raise ValueError("public_base_url: an http:// or https:// URL without query or fragment")
        return value.rstrip("/")

    @field_validator("data_dir")
    @classmethod
    def _expand_home(cls, value: str) -> str:
        return os.path.expanduser(value)

