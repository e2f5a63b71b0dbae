"""Exception handlers: every error the app raises or meets becomes a JSON error body of
:mod:`app.errors` (never FastAPI's own ``{"detail": ...}`` and never a traceback)."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.responses import JSONResponse

from app.errors import ApiError, http_error, internal_error, invalid_body
from app.logs import kv

log = logging.getLogger("mmplan.http")


async def on_api_error(request: Request, exc: ApiError) -> JSONResponse:
    """A route's error answer; a route that logs plan fields logs its status too."""
    fields = getattr(request.state, "log_fields", None)
    if fields is not None:
        fields["plan_status"] = exc.log_status
    return exc.response()


async def on_invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
    """A body that is not JSON (400) or does not fit the schema (422)."""
    return invalid_body(exc.errors()).response()


async def on_http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    """Starlette's own errors: an unknown path, a wrong method, a body it could not read."""
    return http_error(exc.status_code, str(exc.detail), getattr(exc, "headers", None),
                      exc.__cause__).response()


async def on_bug(request: Request, exc: Exception) -> JSONResponse:
    """Anything else: a generic 500 for the client, the traceback in the server log."""
    rid = request.state.request_id
    log.error("%s", kv(request_id=rid, event="unhandled_error", error=type(exc).__name__),
              exc_info=exc)
    return internal_error(rid).response()


def install(app: FastAPI) -> None:
    """Register the handlers above on ``app``."""
    app.add_exception_handler(ApiError, on_api_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestValidationError, on_invalid)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, on_http)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, on_bug)
