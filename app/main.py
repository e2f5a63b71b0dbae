"""The HTTP service. ``create_app()`` builds it from its parts:

- :mod:`app.routes`: the routers (``/health``, ``/robots``, ``/examples``, ``/plan`` and
  ``/plans/{plan_id}``; the status codes of ``POST /plan`` are listed in
  :mod:`app.routes.plan`) and the viewer's (``/viewer``, from :mod:`app.viewer.router`);
- :mod:`app.deps`: what routes depend on (settings, the worker pool, the recent plans, the
  request's id and log fields), kept on ``app.state``;
- :mod:`app.errors`: every error body; :mod:`app.handlers` turns exceptions into them;
- :mod:`app.middleware`: request ids, the 415 and 413 checks, one log line per request.
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator, Callable
from typing import Any

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi_offline import FastAPIOffline

from app import __version__, handlers
from app.middleware import RequestContext
from app.recent_plans import RecentPlans
from app.routes import ROUTERS
from app.schemas import ErrorResponse
from app.settings import Settings
from app.viewer.router import router as viewer_router
from app.workers import WorkerPool

DESCRIPTION = """\
Whole-body motion planning for an arm on a differential-drive base (UR5e on a MiR100).

POST an end-effector pose trajectory (time stamps, world-frame positions, optional [x, y, z, w]
quaternions) to **/plan**; the answer has one row per time stamp: arm joint positions,
velocities and accelerations, base poses and the base's (v, omega) commands, the achieved
end-effector poses, quality metrics, and the same plan as ROS 2 messages
(trajectory_msgs/JointTrajectory and timed geometry_msgs/Twist for cmd_vel).

Units are SI throughout: metres, radians, seconds. Errors always come back as JSON with a
`status` and a `message`; invalid fields are named in `detail`.
"""

VIEWER_ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorResponse, "description": "Malformed JSON (status malformed_json)"},
    404: {"model": ErrorResponse, "description": "The plan's robot is unknown (status "
          "unknown_robot, known_robots listed)"},
    413: {"model": ErrorResponse, "description": "Request body larger than the server's "
          "limit, 8 MiB by default (status body_too_large)"},
}


def create_app(settings: Settings | None = None, pool: WorkerPool | None = None) -> FastAPI:
    """The service. Without ``pool`` it starts (and at shutdown stops) its own worker pool."""
    settings = settings or Settings()
    app = FastAPIOffline(
        title="mmplan", version=__version__, description=DESCRIPTION,
        lifespan=_own_pool(settings) if pool is None else None,
        swagger_ui_parameters={"defaultModelsExpandDepth": 0, "tryItOutEnabled": False})
    app.state.settings = settings
    app.state.pool = pool
    app.state.recent_plans = RecentPlans(settings.warm_start_plans,
                                         int(settings.warm_start_mib * 2**20))
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST"], allow_headers=["*"],
                           expose_headers=["X-Request-ID", "Retry-After"])
    app.add_middleware(RequestContext, max_body_bytes=settings.max_body_bytes)
    handlers.install(app)
    for router in ROUTERS:
        app.include_router(router)
    # The viewer's scene route takes a JSON body, so the handlers and the middleware can answer
    # it 400 and 413, and it answers 404 itself for an unknown robot: its router does not say so.
    app.include_router(viewer_router, responses=VIEWER_ERRORS)
    return app


def _own_pool(settings: Settings
              ) -> Callable[[FastAPI], contextlib.AbstractAsyncContextManager[None]]:
    """The lifespan of an app that runs its own worker pool: started before the first request,
    stopped at shutdown."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.pool = WorkerPool(settings.workers, settings.queue_size,
                                    start_method=settings.start_method).start()
        try:
            yield
        finally:
            app.state.pool.stop()

    return lifespan


def app_from_env() -> FastAPI:
    """uvicorn's factory: ``uvicorn --factory app.main:app_from_env``."""
    return create_app(Settings())
