"""``GET /health``: liveness and the worker pool's state, without a solve."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app import __version__
from app.deps import Pool
from app.schemas import Health

router = APIRouter(tags=["service"])


@router.get("/health", response_model=Health, summary="Liveness and worker state (no solve)")
async def health(pool: Pool) -> dict[str, Any]:
    stats = pool.stats()
    ok = stats["workers_alive"] == stats["workers"]
    return {"status": "ok" if ok else "degraded", "version": __version__, **stats}
