"""The HTTP service: routes, error mapping, request ids and logs. ``create_app()`` builds it.

Status codes of ``POST /plan``:

- 200 a plan;
- 400 malformed JSON (not JSON, not UTF-8, nested too deeply, an integer too long to read);
- 404 unknown robot (the answer lists the known ones);
- 413 body larger than MMPLAN_MAX_BODY_BYTES (8 MiB by default);
- 415 a Content-Type other than application/json (or ``application/*+json``), or none;
- 422 invalid input (``status: invalid_request``, ``detail`` names each field and why) or a plan
  that cannot be made (``status``: unreachable, infeasible, time_limit, max_iterations,
  numerical_error; ``diagnostics`` say where);
- 500 the solver worker died (it is replaced; ``status: worker_died``) or a bug (a generic
  message with the request id; the traceback goes to the server log only);
- 503 every worker busy and the queue full, with ``Retry-After``.
"""

from __future__ import annotations

import contextlib
import logging
import re
import sys
import time
import uuid
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import Body, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse, Response
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException

from app import __version__, examples
from app.convert import PlanOutcome, base_frame, field_loc, plan_job, request_to_problem
from app.logs import kv
from app.schemas import (
    ErrorResponse,
    Health,
    PlanRequest,
    PlanResponse,
    RobotInfo,
    RobotSummary,
)
from app.settings import Settings
from app.warmstarts import WarmStartStore
from app.workers import (
    JobFailedError,
    PoolBusyError,
    PoolClosedError,
    WorkerDiedError,
    WorkerPool,
    WorkerTimeoutError,
)
from robots.spec import REGISTRY, UnknownRobotError, get_robot
from solver.problem import ProblemError

log = logging.getLogger("mmplan.http")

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

_ERROR = {"model": ErrorResponse}
PLAN_RESPONSES: dict[int | str, dict[str, Any]] = {
    400: {**_ERROR, "description": "Malformed JSON (status malformed_json)"},
    404: {**_ERROR, "description": "Unknown robot (status unknown_robot, known_robots listed)"},
    413: {**_ERROR, "description": "Request body larger than the server's limit, 8 MiB by "
          "default (status body_too_large)"},
    415: {**_ERROR, "description": "The body is not declared as JSON: send Content-Type: "
          "application/json (status unsupported_media_type; the message names the type sent)"},
    422: {**_ERROR, "description": "Invalid input (status invalid_request; detail names each "
          "field and why, the first 50 of them), or no plan could be made (status "
          "unreachable, infeasible, time_limit, max_iterations or numerical_error; "
          "diagnostics say where)"},
    500: {**_ERROR, "description": "The solver worker died (status worker_died; it was "
          "replaced and the next request works) or an internal error (status internal_error; "
          "the message gives the request id to find the details in the server log)"},
    503: {**_ERROR, "description": "All solver workers busy and the queue full (status busy); "
          "retry after the Retry-After header's seconds",
          "headers": {"Retry-After": {"description": "seconds to wait",
                                      "schema": {"type": "integer"}}}},
}

# The request example of /plan in the docs (and in openapi/openapi.json): the seed's ellipse.
# Module level, because FastAPI evaluates the (postponed) annotations in the module's globals.
_PLAN_BODY = Body(openapi_examples={
    "ellipse": {"summary": "The seed's ellipse (cyclic)",
                "description": examples.DESCRIPTIONS["ellipse"],
                "value": examples.example("ellipse")}})

# The docs pages load everything from this service. ReDoc's bundle also shows a "by Redocly"
# logo from a CDN; this policy stops the browser from ever fetching it (the page is unchanged).
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
            "worker-src 'self' blob:; connect-src 'self'")
DOCS_PATHS = ("/docs", "/redoc")

_REQUEST_ID = re.compile(r"^[A-Za-z0-9._-]{1,64}$")

# Routes that take a JSON body; any other declared Content-Type is a 415 before the body is read.
JSON_BODY_ROUTES = {("POST", "/plan")}


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/")
                                            and media.endswith("+json"))


def _unsupported_media_type(method: str, path: str, content_type: str | None) -> str:
    got = (f"got Content-Type {content_type[:100]!r}" if content_type
           else "no Content-Type header was sent")
    return f"{method} {path} takes a JSON body: send Content-Type: application/json ({got})"


def error(http_status: int, status: str, message: str, headers: dict[str, str] | None = None,
          **extra: Any) -> JSONResponse:
    body = ErrorResponse(status=status, message=message, **extra).model_dump(mode="json")
    return JSONResponse(body, status_code=http_status, headers=headers)


class RequestContext:
    """Pure ASGI middleware: a request id per request (X-Request-ID in and out), the body-size
    limit (413) and one structured log line per request."""

    def __init__(self, app: Any, max_body_bytes: int) -> None:
        self.app = app
        self.max_body_bytes = max_body_bytes

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1")
                   for k, v in scope.get("headers", [])}
        rid = headers.get("x-request-id", "")
        if not _REQUEST_ID.match(rid):
            rid = uuid.uuid4().hex[:12]
        state = scope.setdefault("state", {})
        state["request_id"] = rid
        started = time.perf_counter()
        sent_status: list[int] = []

        async def send_wrapper(message: dict) -> None:
            if message["type"] == "http.response.start":
                sent_status.append(message["status"])
                message.setdefault("headers", [])
                extra_headers = [(b"x-request-id", rid.encode())]
                if scope.get("path") in DOCS_PATHS:
                    extra_headers.append((b"content-security-policy", DOCS_CSP.encode()))
                message["headers"] = [*message["headers"], *extra_headers]
            await send(message)

        try:
            method, path = scope.get("method", ""), scope.get("path", "")
            ctype = headers.get("content-type")
            if (method, path) in JSON_BODY_ROUTES and not _is_json(ctype or ""):
                response = error(415, "unsupported_media_type",
                                 _unsupported_media_type(method, path, ctype))
                await response(scope, receive, send_wrapper)
                return
            receive_body = await self._bounded_body(headers, receive)
            if receive_body is None:
                response = error(413, "body_too_large",
                                 f"request body larger than {self.max_body_bytes} bytes "
                                 "(MMPLAN_MAX_BODY_BYTES)")
                await response(scope, receive, send_wrapper)
            else:
                await self.app(scope, receive_body, send_wrapper)
        finally:
            path = scope.get("path", "")
            plan = state.get("plan_log", {})
            level = logging.INFO
            if path in ("/health",) or path.startswith("/static-offline-docs"):
                level = logging.DEBUG
            log.log(level, "%s", kv(request_id=rid, method=scope.get("method"), path=path,
                                    http_status=sent_status[0] if sent_status else None,
                                    **plan,
                                    duration_ms=(time.perf_counter() - started) * 1e3))

    async def _bounded_body(self, headers: dict[str, str], receive: Any) -> Any:
        """A receive callable replaying the whole body, or None when it is over the limit."""
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body_bytes:
            return None
        chunks: list[bytes] = []
        size = 0
        extra: list[dict] = []
        while True:
            message = await receive()
            if message["type"] != "http.request":
                extra.append(message)
                break
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body_bytes:
                return None
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        replay = [{"type": "http.request", "body": b"".join(chunks), "more_body": False}, *extra]

        async def receive_replay() -> dict:
            if replay:
                return replay.pop(0)
            return await receive()

        return receive_replay


# At most this many entries in an error's ``detail``: a body of a million wrong values must not
# come back as a response larger than the body (the message gives the total).
MAX_DETAIL = 50


def _validation_detail(exc: RequestValidationError) -> list[dict[str, Any]]:
    out = []
    for err in exc.errors()[:MAX_DETAIL]:
        loc = [p if isinstance(p, (str, int)) else str(p) for p in err.get("loc", ())]
        out.append({"loc": loc, "msg": str(err.get("msg", "")), "type": str(err.get("type", ""))})
    return out


def _describe(detail: list[dict[str, Any]], total: int) -> str:
    parts = []
    for d in detail[:5]:
        where = ".".join(str(p) for p in d["loc"] if p != "body")
        parts.append(f"{where}: {d['msg']}" if where else d["msg"])
    more = f" (and {total - 5} more)" if total > 5 else ""
    listed = f"; detail lists the first {len(detail)}" if total > len(detail) else ""
    return "; ".join(parts) + more + listed


def _parse_failure(cause: BaseException | None) -> str | None:
    """A clear message for a body FastAPI could not parse (its own says only that it failed)."""
    if isinstance(cause, RecursionError):
        return "the body is JSON nested too deeply to read"
    if isinstance(cause, UnicodeDecodeError):
        return f"the body is not valid UTF-8: {cause.reason} at byte {cause.start}"
    if isinstance(cause, ValueError) and "digits" in str(cause):
        return (f"the body has an integer of more than {sys.get_int_max_str_digits()} digits, "
                "too long to read")
    if cause is not None:
        return "the body could not be read as JSON"
    return None


def create_app(settings: Settings | None = None, pool: WorkerPool | None = None) -> FastAPI:
    """The service. Without ``pool`` it starts (and at shutdown stops) its own worker pool."""
    settings = settings or Settings()
    own_pool = pool is None

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if own_pool:
            app.state.pool = WorkerPool(settings.workers, settings.queue_size,
                                        start_method=settings.start_method).start()
        try:
            yield
        finally:
            if own_pool:
                app.state.pool.stop()

    app = FastAPIOffline(
        title="mmplan",
        version=__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        swagger_ui_parameters={"defaultModelsExpandDepth": 0, "tryItOutEnabled": False},
    )
    app.state.settings = settings
    app.state.pool = pool
    app.state.warm_starts = WarmStartStore(settings.warm_start_plans,
                                           int(settings.warm_start_mib * 2**20))
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST"], allow_headers=["*"],
                           expose_headers=["X-Request-ID", "Retry-After"])
    app.add_middleware(RequestContext, max_body_bytes=settings.max_body_bytes)

    @app.exception_handler(RequestValidationError)
    async def on_invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        detail = _validation_detail(exc)
        bad_json = [e for e in exc.errors() if e.get("type") == "json_invalid"]
        if bad_json:
            loc = bad_json[0].get("loc", ())
            at = f" at character {loc[-1]}" if loc and isinstance(loc[-1], int) else ""
            why = str((bad_json[0].get("ctx") or {}).get("error", "JSON decode error"))
            why = why.removesuffix(" at")
            return error(400, "malformed_json", f"the body is not valid JSON: {why}{at}",
                         detail=detail)
        return error(422, "invalid_request", _describe(detail, len(exc.errors())),
                     detail=detail)

    @app.exception_handler(StarletteHTTPException)
    async def on_http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        status = {400: "malformed_json", 404: "not_found",
                  405: "method_not_allowed"}.get(exc.status_code, "http_error")
        message = str(exc.detail)
        if exc.status_code == 400:
            message = _parse_failure(exc.__cause__) or message
        return error(exc.status_code, status, message, headers=getattr(exc, "headers", None))

    @app.exception_handler(Exception)
    async def on_bug(request: Request, exc: Exception) -> JSONResponse:
        # The client gets no exception text (it may hold paths, code or data); the log has all.
        rid = request.state.request_id
        log.error("%s", kv(request_id=rid, event="unhandled_error", error=type(exc).__name__),
                  exc_info=exc)
        return error(500, "internal_error",
                     f"internal error; the server log has the details under request_id={rid}")

    # ------------------------------------------------------------------ routes

    @app.get("/health", response_model=Health, tags=["service"],
             summary="Liveness and worker state (no solve)")
    async def health(request: Request) -> dict[str, Any]:
        pool: WorkerPool = request.app.state.pool
        stats = pool.stats()
        ok = stats["workers_alive"] == stats["workers"]
        return {"status": "ok" if ok else "degraded", "version": __version__, **stats}

    @app.get("/robots", response_model=list[RobotSummary], tags=["robots"],
             summary="The robots that can be planned for")
    async def robots() -> list[dict[str, Any]]:
        return [{"name": s.name, "description": s.description, "joint_names": list(s.arm_joints),
                 "ee_frame": s.ee_frame} for s in REGISTRY.values()]

    @app.get("/robots/{name}", response_model=RobotInfo, tags=["robots"],
             summary="One robot: joint names, limits, mount, frames",
             responses={404: {**_ERROR, "description": "Unknown robot"}})
    async def robot(name: str) -> Any:
        try:
            spec = get_robot(name)
        except UnknownRobotError as exc:
            return error(404, "unknown_robot", str(exc), known_robots=exc.known)
        lim = spec.limits
        return {
            "name": spec.name, "description": spec.description,
            "joint_names": list(spec.arm_joints), "ee_frame": spec.ee_frame,
            "base_frame": base_frame(spec),
            "limits": {k: list(v) if isinstance(v, tuple) else v
                       for k, v in lim.__dict__.items()},
            "mount": {"xyz_m": list(spec.mount_xyz_m), "rpy_rad": list(spec.mount_rpy_rad)},
            "q_nominal_rad": list(spec.q_nominal_rad), "frames": list(spec.frames),
            "urdf_file": spec.urdf_file,
        }

    @app.get("/examples", response_model=dict[str, PlanRequest], tags=["examples"],
             summary="The seed's trajectories as ready-to-POST /plan requests")
    async def list_examples() -> dict[str, Any]:
        return {name: examples.example(name) for name in examples.names()}

    @app.get("/examples/{name}", response_model=PlanRequest, tags=["examples"],
             summary="One example request (ellipse, infinity, triangle)",
             responses={404: {**_ERROR, "description": "No such example"}})
    async def get_example(name: str) -> Any:
        try:
            return examples.example(name)
        except KeyError:
            return error(404, "not_found",
                         f"no example {name!r}; known: {', '.join(examples.names())}")

    @app.post("/plan", response_model=PlanResponse, tags=["planning"],
              summary="Plan a whole-body motion along an end-effector pose trajectory",
              responses=PLAN_RESPONSES)
    async def plan(
        request: Request,
        body: Annotated[PlanRequest, _PLAN_BODY],
    ) -> Any:
        settings_: Settings = request.app.state.settings
        plan_log: dict[str, Any] = {"robot": body.robot, "samples": len(body.trajectory.times)}
        request.state.plan_log = plan_log
        try:
            problem = request_to_problem(body, max_samples=settings_.max_samples,
                                         max_solve_time_s=settings_.max_solve_time_s)
        except UnknownRobotError as exc:
            plan_log["plan_status"] = "unknown_robot"
            return error(404, "unknown_robot", str(exc), known_robots=exc.known)
        except ProblemError as exc:
            plan_log["plan_status"] = "invalid_request"
            detail = [{"loc": field_loc(exc.field), "msg": exc.reason, "type": "value_error"}]
            return error(422, "invalid_request", f"{exc.field}: {exc.reason}", detail=detail)
        pool: WorkerPool = request.app.state.pool
        n = len(body.trajectory.times)
        timeout_s = (problem.max_solve_time_s + settings_.grace_s
                     + settings_.grace_per_sample_s * n)
        plan_log["budget_s"] = float(problem.max_solve_time_s)
        store: WarmStartStore = request.app.state.warm_starts
        blob, note = None, ""
        if body.warm_start_plan_id is not None:
            blob = store.get(body.warm_start_plan_id)
            if not store.enabled:
                note = "warm starts are off on this server (MMPLAN_WARM_START_*): planned cold"
            elif blob is None:
                note = (f"warm start plan {body.warm_start_plan_id} is unknown or expired: "
                        "planned cold")
        plan_id = store.new_id() if store.enabled else None
        try:
            outcome: PlanOutcome = await pool.run(plan_job, problem, blob, plan_id, note,
                                                  store.max_bytes, timeout_s=timeout_s)
        except PoolBusyError as exc:
            plan_log["plan_status"] = "busy"
            return error(503, "busy", f"{exc}; retry in {settings_.retry_after_s} s",
                         headers={"Retry-After": str(settings_.retry_after_s)})
        except PoolClosedError as exc:
            plan_log["plan_status"] = "unavailable"
            return error(503, "busy", str(exc),
                         headers={"Retry-After": str(settings_.retry_after_s)})
        except WorkerTimeoutError as exc:
            plan_log["plan_status"] = "time_limit"
            return error(422, "time_limit",
                         f"the time budget of {problem.max_solve_time_s:g} s (plus "
                         f"{timeout_s - problem.max_solve_time_s:.0f} s grace) was spent: {exc}")
        except WorkerDiedError as exc:
            plan_log["plan_status"] = "worker_died"
            log.error("%s", kv(request_id=request.state.request_id, event="worker_died",
                               pid=exc.pid, exitcode=exc.exitcode))
            return error(500, "worker_died", str(exc))
        except JobFailedError as exc:
            plan_log["plan_status"] = "internal_error"
            rid = request.state.request_id
            log.error("%s\n%s", kv(request_id=rid, event="job_failed", error=str(exc)),
                      exc.remote_traceback)
            return error(500, "internal_error", "the planner failed unexpectedly; the server "
                         f"log has the details under request_id={rid}")
        plan_log.update(plan_status=outcome.status, iterations=outcome.iterations,
                        build_time_s=outcome.build_time_s, solve_time_s=outcome.solve_time_s,
                        warm_start=outcome.warm_started)
        if outcome.warm_start is not None and plan_id is not None:
            store.put(plan_id, outcome.warm_start)
        return Response(outcome.body, status_code=outcome.http_status,
                        media_type="application/json")

    return app


def app_from_env() -> FastAPI:
    """uvicorn's factory: ``uvicorn --factory app.main:app_from_env``."""
    return create_app(Settings())
