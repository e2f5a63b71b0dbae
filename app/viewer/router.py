"""The viewer in the service: ``GET /viewer`` serves the page (a plan JSON is loaded from a file
picker or by drag-and-drop; ``?plan_id=...`` fetches ``GET /plans/{plan_id}`` from the same
origin), and ``POST /viewer/scene`` turns a plan (and its request) into what the page draws:
the robot's poses come from Pinocchio here, so the page needs no kinematics of its own.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import HTMLResponse, JSONResponse
from pydantic import BaseModel, Field

from app.viewer import PlanDataError, render_service_page, scene_data

router = APIRouter(tags=["viewer"])


class SceneRequest(BaseModel):
    """A plan to draw, with its request when known."""

    plan: dict[str, Any] = Field(description="a plan as POST /plan answers it")
    request: dict[str, Any] | None = Field(
        None, description="its request: the requested path, the tracking error, obstacles")


@router.get("/viewer", response_class=HTMLResponse,
            summary="The 3-D plan viewer (a page; load a plan JSON or name a plan_id)")
def viewer_page(plan_id: str | None = None) -> HTMLResponse:
    """The page; with ``plan_id`` it loads that recent plan from ``GET /plans/{plan_id}``."""
    del plan_id  # read by the page's script from its own URL
    return HTMLResponse(render_service_page(), headers={"Cache-Control": "no-cache"})


@router.post("/viewer/scene", summary="What the viewer draws for a plan (robot poses per frame)")
def viewer_scene(body: SceneRequest) -> JSONResponse:
    """The scene JSON of :func:`app.viewer.scene_data`; 422 for a plan without a trajectory, 404
    for an unknown robot."""
    from robots.spec import UnknownRobotError

    try:
        return JSONResponse(scene_data(body.plan, body.request))
    except UnknownRobotError as exc:
        return JSONResponse({"status": "unknown_robot", "message": str(exc),
                             "known_robots": exc.known}, status_code=404)
    except (PlanDataError, KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        return JSONResponse({"status": "invalid_plan",
                             "message": f"cannot draw this plan: {exc}"}, status_code=422)
