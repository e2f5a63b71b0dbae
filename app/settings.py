"""Service settings, read from environment variables prefixed ``MMPLAN_`` (e.g. MMPLAN_PORT)."""

from __future__ import annotations

import os

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


def _default_workers() -> int:
    # Leave one core to the event loop and the OS on small machines; solves are single-threaded.
    return max(1, min(4, (os.cpu_count() or 2) - 1))


class Settings(BaseSettings):
    """Every knob of the service; each one is also an environment variable ``MMPLAN_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="MMPLAN_", extra="ignore")

    host: str = Field("127.0.0.1", description="address to bind; 0.0.0.0 inside a container")
    port: int = Field(8000, ge=1, le=65535)
    workers: int = Field(default_factory=_default_workers, ge=1, le=64,
                         description="solver worker processes")
    queue_size: int = Field(8, ge=0, le=10000,
                            description="requests allowed to wait for a free worker; past that 503")
    max_samples: int = Field(20000, ge=2, description="largest N+1 accepted in one request")
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1024,
                                description="largest request body in bytes; past it 413")
    max_solve_time_s: float = Field(120.0, gt=0, le=3600,
                                    description="cap (and default) of a request's time budget")
    grace_s: float = Field(15.0, ge=0,
                           description="slack past the budget (NLP build, initial guess, result "
                           "packing) before a worker is declared hung, killed and replaced")
    grace_per_sample_s: float = Field(0.01, ge=0,
                                      description="more slack per sample: the build grows with N")
    retry_after_s: int = Field(5, ge=1, description="Retry-After sent with 503 when busy")
    warm_start_plans: int = Field(64, ge=0, le=100000,
                                  description="recent plans kept for warm_start_plan_id and "
                                  "GET /plans/{plan_id} (0: none)")
    warm_start_mib: float = Field(256.0, ge=0,
                                  description="memory those plans (warm-start data and answer "
                                  "bodies) may take, MiB")
    cors_origins: list[str] = Field(default_factory=list,
                                    description="allowed CORS origins (JSON list); none by default")
    progress_interval_s: float = Field(2.0, ge=0,
                                       description="a plan's progress is logged this often "
                                       "(iterations, constraint violation, time left); 0: never")
    log_level: str = Field("info")
    start_method: str = Field("spawn", pattern="^(spawn|forkserver)$",
                              description="multiprocessing start method of the workers")
