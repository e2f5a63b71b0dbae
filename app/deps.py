"""What the routes depend on, as FastAPI dependencies: the settings, the solver worker pool,
the store of recent plans, and the request's context (its id and the fields of its log line).

``create_app`` puts the first three on ``app.state``; tests may swap any of them with
``app.dependency_overrides``. In a route: ``async def plan(pool: Pool, ...)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any

from fastapi import Depends, Request

from app.recent_plans import RecentPlans
from app.settings import Settings
from app.workers import WorkerPool


@dataclass
class RequestInfo:
    """One request's id (from X-Request-ID or made up) and the fields its log line gets (the
    middleware in :mod:`app.middleware` writes the line when the answer has gone)."""

    request_id: str
    log: dict[str, Any] = field(default_factory=dict)


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_pool(request: Request) -> WorkerPool:
    return request.app.state.pool


async def get_recent_plans(request: Request) -> RecentPlans:
    return request.app.state.recent_plans


async def get_request_info(request: Request) -> RequestInfo:
    info = RequestInfo(request_id=request.state.request_id)
    request.state.log_fields = info.log  # the middleware reads them for the log line
    return info


# The getters are ``async def``: FastAPI runs a plain ``def`` dependency on its thread pool,
# and these only read attributes (four thread hops a /plan request, each ~0.05-1 ms by load).
AppSettings = Annotated[Settings, Depends(get_settings)]
Pool = Annotated[WorkerPool, Depends(get_pool)]
Plans = Annotated[RecentPlans, Depends(get_recent_plans)]
Info = Annotated[RequestInfo, Depends(get_request_info)]
