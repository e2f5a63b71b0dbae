"""``POST /plan`` (plan a whole-body motion in a solver worker) and ``GET /plans/{plan_id}``
(a recent plan again, as ``POST /plan`` answered it).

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

import logging
from typing import Annotated, Any

from fastapi import APIRouter, Body, Path
from fastapi.responses import Response

from app import errors, examples
from app.convert import PlanOutcome, RosOptions, request_to_problem, ros_options
from app.deps import AppSettings, Info, Plans, Pool, RequestInfo
from app.errors import ApiError
from app.logs import kv
from app.progress import log_progress, plan_job_with_progress
from app.recent_plans import RecentPlans
from app.schemas import ErrorResponse, PlanRequest, PlanResponse
from app.settings import Settings
from app.workers import (
    JobFailedError,
    PoolBusyError,
    PoolClosedError,
    PoolError,
    WorkerDiedError,
    WorkerPool,
    WorkerTimeoutError,
)
from robots.spec import UnknownRobotError
from solver.problem import PlanningProblem, ProblemError

log = logging.getLogger("mmplan.http")

router = APIRouter(tags=["planning"])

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
GET_PLAN_RESPONSES: dict[int | str, dict[str, Any]] = {
    404: {**_ERROR, "description": "No such plan kept: unknown, or expired (status not_found)"},
}

# The request example of /plan in the docs (and in openapi/openapi.json): the seed's ellipse.
# Module level, because FastAPI evaluates the (postponed) annotations in the module's globals.
_PLAN_BODY = Body(openapi_examples={
    "ellipse": {"summary": "The seed's ellipse (cyclic)",
                "description": examples.DESCRIPTIONS["ellipse"],
                "value": examples.example("ellipse")},
    "table": {"summary": "A print beside a table, kept 2 cm clear of it",
              "description": examples.DESCRIPTIONS["table"],
              "value": examples.example("table")}})
_PLAN_ID = Path(pattern=r"^[0-9a-f]{32}$", description="the plan_id of a POST /plan answer")


@router.post("/plan", response_model=PlanResponse, responses=PLAN_RESPONSES,
             summary="Plan a whole-body motion along an end-effector pose trajectory")
async def plan(body: Annotated[PlanRequest, _PLAN_BODY], settings: AppSettings, pool: Pool,
               plans: Plans, info: Info) -> Response:
    info.log.update(robot=body.robot, samples=len(body.trajectory.times))
    problem = _problem(body, settings)
    warm_start, note = _warm_start(plans, body.warm_start_plan_id)
    plan_id = plans.new_id() if plans.enabled else None
    outcome = await _solve(pool, settings, info, problem, warm_start, plan_id, note,
                           plans.max_bytes, ros_options(body))
    info.log.update(plan_status=outcome.status, iterations=outcome.iterations,
                    build_time_s=outcome.build_time_s, solve_time_s=outcome.solve_time_s,
                    warm_start=outcome.warm_started)
    if outcome.warm_start is not None and plan_id is not None:
        plans.put(plan_id, outcome.warm_start, outcome.body)
    return Response(outcome.body, status_code=outcome.http_status,
                    media_type="application/json")


@router.get("/plans/{plan_id}", response_model=PlanResponse, responses=GET_PLAN_RESPONSES,
            summary="A recent plan again, exactly as POST /plan answered it")
async def get_plan(plan_id: Annotated[str, _PLAN_ID], settings: AppSettings,
                   plans: Plans) -> Response:
    body = plans.body(plan_id)
    if body is None:
        raise errors.not_found(f"plan {plan_id} is unknown or expired: {_kept(settings)}")
    return Response(body, media_type="application/json")


def _kept(settings: Settings) -> str:
    """What the server keeps, for the message of an unknown plan id."""
    if settings.warm_start_plans == 0 or settings.warm_start_mib == 0:
        return "this server keeps no plans (MMPLAN_WARM_START_PLANS, MMPLAN_WARM_START_MIB)"
    return (f"the server keeps the {settings.warm_start_plans} most recent plans within "
            f"{settings.warm_start_mib:g} MiB (MMPLAN_WARM_START_PLANS, MMPLAN_WARM_START_MIB)")


def _problem(body: PlanRequest, settings: Settings) -> PlanningProblem:
    """The core's problem, or the 404/422 naming the robot or the field."""
    try:
        return request_to_problem(body, max_samples=settings.max_samples,
                                  max_solve_time_s=settings.max_solve_time_s)
    except UnknownRobotError as exc:
        raise errors.unknown_robot(str(exc), exc.known) from None
    except ProblemError as exc:
        raise errors.invalid_field(exc.field, exc.reason) from None


def _warm_start(plans: RecentPlans, plan_id: str | None) -> tuple[bytes | None, str]:
    """The warm-start blob named by the request (or None) and a note for the plan's message
    when it names one the server cannot use."""
    if plan_id is None:
        return None, ""
    blob = plans.warm_start(plan_id)
    if not plans.enabled:
        return None, "warm starts are off on this server (MMPLAN_WARM_START_*): planned cold"
    if blob is None:
        return None, f"warm start plan {plan_id} is unknown or expired: planned cold"
    return blob, ""


async def _solve(pool: WorkerPool, settings: Settings, info: RequestInfo,
                 problem: PlanningProblem, warm_start: bytes | None, plan_id: str | None,
                 note: str, max_warm_start_bytes: int, ros: RosOptions) -> PlanOutcome:
    """Run :func:`app.convert.plan_job` in a worker, within the budget plus the grace, its
    progress logged every ``settings.progress_interval_s`` (:mod:`app.progress`)."""
    budget_s = float(problem.max_solve_time_s)
    timeout_s = (budget_s + settings.grace_s
                 + settings.grace_per_sample_s * problem.t_s.size)
    info.log["budget_s"] = budget_s
    try:
        return await pool.run(plan_job_with_progress, settings.progress_interval_s, problem,
                              warm_start, plan_id, note, max_warm_start_bytes, ros,
                              timeout_s=timeout_s, on_progress=log_progress(info.request_id))
    except PoolError as exc:
        raise _pool_failure(exc, settings, info, budget_s, timeout_s - budget_s) from exc


def _pool_failure(exc: PoolError, settings: Settings, info: RequestInfo, budget_s: float,
                  grace_s: float) -> ApiError:
    """The answer to a job the pool could not run or finish (the worker is replaced)."""
    retry_s = settings.retry_after_s
    match exc:
        case PoolBusyError():
            return errors.busy(f"{exc}; retry in {retry_s} s", retry_s)
        case PoolClosedError():
            return errors.busy(str(exc), retry_s, log_status="unavailable")
        case WorkerTimeoutError():
            return errors.time_limit(budget_s, grace_s, str(exc))
        case WorkerDiedError():
            log.error("%s", kv(request_id=info.request_id, event="worker_died", pid=exc.pid,
                               exitcode=exc.exitcode))
            return errors.worker_died(str(exc))
        case JobFailedError():
            log.error("%s\n%s", kv(request_id=info.request_id, event="job_failed",
                                   error=str(exc)), exc.remote_traceback)
            return errors.internal_error(info.request_id, "the planner failed unexpectedly")
    return errors.internal_error(info.request_id)
