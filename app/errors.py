"""Every error answer of the service, built in one place.

An error body has the keys of :class:`app.schemas.ErrorResponse`, always all of them (``null``
where they do not apply): ``status`` (machine-readable), ``message`` (for people), ``detail``
(the invalid fields), ``diagnostics`` and ``solver`` (a plan that could not be made) and
``known_robots``. Routes raise :class:`ApiError`; the handler in :mod:`app.handlers` renders it.
The solver workers build their bodies (a failed plan, a check only the core can make) with
:func:`error_body` too, so the HTTP process and the workers answer alike.

Light on purpose: the workers import this module (through :mod:`app.convert`) and must not pay
for the web framework; only the response class of Starlette is imported, and only when a
response is made.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from app.schemas import ErrorResponse

if TYPE_CHECKING:
    from starlette.responses import JSONResponse

# The keys of every error body, in the schema's order.
ERROR_KEYS = tuple(ErrorResponse.model_fields)

# At most this many entries in an error's ``detail``: a body of a million wrong values must not
# come back as a response larger than the body (the message gives the total).
MAX_DETAIL = 50


def error_body(status: str, message: str, **extra: Any) -> dict[str, Any]:
    """The JSON-ready body of an error: every key of ErrorResponse, ``None`` where not given.

    ``extra`` takes the other keys of ErrorResponse only (``detail``, ``diagnostics``,
    ``solver``, ``known_robots``); their values must already be JSON-ready.
    """
    unknown = set(extra) - set(ERROR_KEYS)
    if unknown:
        raise TypeError(f"not a field of ErrorResponse: {', '.join(sorted(unknown))}")
    return {key: None for key in ERROR_KEYS} | {"status": status, "message": message, **extra}


class ApiError(Exception):
    """An error answer raised by a route; :mod:`app.handlers` turns it into the response.

    ``log_status`` is the ``plan_status`` of the request's log line when it differs from the
    body's ``status`` (e.g. a stopped pool answers ``busy`` but logs ``unavailable``).
    """

    def __init__(self, http_status: int, status: str, message: str, *,
                 headers: Mapping[str, str] | None = None, log_status: str | None = None,
                 **extra: Any) -> None:
        super().__init__(message)
        self.http_status = http_status
        self.status = status
        self.message = message
        self.headers = dict(headers) if headers else None
        self.log_status = log_status or status
        self.body = error_body(status, message, **extra)

    def response(self) -> JSONResponse:
        from starlette.responses import JSONResponse

        return JSONResponse(self.body, status_code=self.http_status, headers=self.headers)


# ------------------------------------------------------------------------- invalid input


def field_loc(field: str) -> list[str | int]:
    """'trajectory.times' -> ['body', 'trajectory', 'times'] (FastAPI's location style)."""
    return ["body", *[int(p) if p.isdigit() else p for p in field.split(".") if p]]


def invalid_field(field: str, reason: str) -> ApiError:
    """422 invalid_request for one field of the body (a check made after parsing), e.g.
    ``invalid_field("trajectory.times", "must be strictly increasing")``."""
    return ApiError(422, "invalid_request", f"{field}: {reason}",
                    detail=[{"loc": field_loc(field), "msg": reason, "type": "value_error"}])


def validation_detail(errors: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The first MAX_DETAIL of pydantic's errors as ErrorDetail dicts (loc, msg, type)."""
    out = []
    for err in errors[:MAX_DETAIL]:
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


def invalid_body(errors: Sequence[Mapping[str, Any]]) -> ApiError:
    """400 malformed_json when the body is not JSON, else 422 invalid_request naming each
    invalid field (the first MAX_DETAIL; the message sums up the first five)."""
    detail = validation_detail(errors)
    bad_json = [e for e in errors if e.get("type") == "json_invalid"]
    if bad_json:
        loc = bad_json[0].get("loc", ())
        at = f" at character {loc[-1]}" if loc and isinstance(loc[-1], int) else ""
        why = str((bad_json[0].get("ctx") or {}).get("error", "JSON decode error"))
        why = why.removesuffix(" at")
        return ApiError(400, "malformed_json", f"the body is not valid JSON: {why}{at}",
                        detail=detail)
    return ApiError(422, "invalid_request", _describe(detail, len(errors)), detail=detail)


def parse_failure(cause: BaseException | None) -> str | None:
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


def http_error(http_status: int, message: str, headers: Mapping[str, str] | None = None,
               cause: BaseException | None = None) -> ApiError:
    """Starlette's own HTTP errors (unknown path 404, 405, a body it could not read 400)."""
    status = {400: "malformed_json", 404: "not_found",
              405: "method_not_allowed"}.get(http_status, "http_error")
    if http_status == 400:
        message = parse_failure(cause) or message
    return ApiError(http_status, status, message, headers=headers)


def unsupported_media_type(method: str, path: str, content_type: str | None) -> ApiError:
    """415: a JSON route sent a body of another type (or of none)."""
    got = (f"got Content-Type {content_type[:100]!r}" if content_type
           else "no Content-Type header was sent")
    return ApiError(415, "unsupported_media_type",
                    f"{method} {path} takes a JSON body: send Content-Type: application/json "
                    f"({got})")


def body_too_large(max_body_bytes: int) -> ApiError:
    """413: the body is over MMPLAN_MAX_BODY_BYTES."""
    return ApiError(413, "body_too_large", f"request body larger than {max_body_bytes} bytes "
                    "(MMPLAN_MAX_BODY_BYTES)")


# ------------------------------------------------------------------------- not found


def unknown_robot(message: str, known: Sequence[str]) -> ApiError:
    """404 unknown_robot, listing the robots there are."""
    return ApiError(404, "unknown_robot", message, known_robots=list(known))


def not_found(message: str) -> ApiError:
    """404 not_found (an example, a plan id) with a message saying what is known."""
    return ApiError(404, "not_found", message)


# ------------------------------------------------------------------------- the solver pool


def busy(message: str, retry_after_s: int, log_status: str = "busy") -> ApiError:
    """503 busy with Retry-After: every worker busy and the queue full (or the pool stopped)."""
    return ApiError(503, "busy", message, headers={"Retry-After": str(retry_after_s)},
                    log_status=log_status)


def time_limit(budget_s: float, grace_s: float, why: str) -> ApiError:
    """422 time_limit: the worker overran the budget and its grace and was replaced."""
    return ApiError(422, "time_limit", f"the time budget of {budget_s:g} s (plus "
                    f"{grace_s:.0f} s grace) was spent: {why}")


def worker_died(message: str) -> ApiError:
    """500 worker_died: the solver process died during the job (it was replaced)."""
    return ApiError(500, "worker_died", message)


def internal_error(request_id: str, what: str = "internal error") -> ApiError:
    """500 internal_error: no exception text for the client (it may hold paths, code or data);
    the server log has it under the request id."""
    return ApiError(500, "internal_error",
                    f"{what}; the server log has the details under request_id={request_id}")
