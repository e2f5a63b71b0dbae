"""``GET /examples`` and ``GET /examples/{name}``: the seed's trajectories as ready-to-POST
``/plan`` requests."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app import examples
from app.errors import not_found
from app.schemas import ErrorResponse, PlanRequest

router = APIRouter(tags=["examples"])


@router.get("/examples", response_model=dict[str, PlanRequest],
            summary="The seed's trajectories as ready-to-POST /plan requests")
async def list_examples() -> dict[str, Any]:
    return {name: examples.example(name) for name in examples.names()}


@router.get("/examples/{name}", response_model=PlanRequest,
            summary="One example request (ellipse, infinity, triangle)",
            responses={404: {"model": ErrorResponse, "description": "No such example"}})
async def get_example(name: str) -> Any:
    try:
        return examples.example(name)
    except KeyError:
        raise not_found(f"no example {name!r}; known: {', '.join(examples.names())}") from None
