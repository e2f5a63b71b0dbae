"""The service's ASGI middleware: a request id per request (X-Request-ID in and out), the
checks made before a body is read (415 for a JSON route sent another type, 413 past the size
limit), the docs pages' Content-Security-Policy, and one structured log line per request."""

from __future__ import annotations

import logging
import re
import time
import uuid
from typing import Any

from app.errors import body_too_large, unsupported_media_type
from app.logs import kv

log = logging.getLogger("mmplan.http")

# The docs pages load everything from this service. ReDoc's bundle also shows a "by Redocly"
# logo from a CDN; this policy stops the browser from ever fetching it (the page is unchanged).
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
            "worker-src 'self' blob:; connect-src 'self'")
DOCS_PATHS = ("/docs", "/redoc")

_REQUEST_ID = re.compile(r"^[A-Za-z0-9._-]{1,64}$")

# Routes that take a JSON body; any other declared Content-Type is a 415 before the body is read.
JSON_BODY_ROUTES = {("POST", "/plan")}

# Polled often: their log lines are DEBUG, not INFO.
_QUIET_PATHS = ("/health",)
_QUIET_PREFIXES = ("/static-offline-docs",)


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (media.startswith("application/")
                                            and media.endswith("+json"))


class RequestContext:
    """Pure ASGI middleware around the whole app (see the module docstring).

    Routes add fields to the log line through :class:`app.deps.RequestInfo`, which keeps them
    in the request state under ``log_fields``."""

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
        send_wrapper = _stamping(send, scope, rid, sent_status)
        try:
            method, path = scope.get("method", ""), scope.get("path", "")
            ctype = headers.get("content-type")
            if (method, path) in JSON_BODY_ROUTES and not _is_json(ctype or ""):
                response = unsupported_media_type(method, path, ctype).response()
                await response(scope, receive, send_wrapper)
                return
            receive_body = await self._bounded_body(headers, receive)
            if receive_body is None:
                response = body_too_large(self.max_body_bytes).response()
                await response(scope, receive, send_wrapper)
            else:
                await self.app(scope, receive_body, send_wrapper)
        finally:
            _log_line(scope, rid, sent_status[0] if sent_status else None,
                      state.get("log_fields", {}), time.perf_counter() - started)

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


def _stamping(send: Any, scope: dict, rid: str, sent_status: list[int]) -> Any:
    """``send`` that adds X-Request-ID (and the docs' CSP) to the answer and notes its status."""

    async def send_wrapper(message: dict) -> None:
        if message["type"] == "http.response.start":
            sent_status.append(message["status"])
            extra_headers = [(b"x-request-id", rid.encode())]
            if scope.get("path") in DOCS_PATHS:
                extra_headers.append((b"content-security-policy", DOCS_CSP.encode()))
            message["headers"] = [*message.get("headers", []), *extra_headers]
        await send(message)

    return send_wrapper


def _log_line(scope: dict, rid: str, http_status: int | None, fields: dict[str, Any],
              duration_s: float) -> None:
    path = scope.get("path", "")
    quiet = path in _QUIET_PATHS or path.startswith(_QUIET_PREFIXES)
    log.log(logging.DEBUG if quiet else logging.INFO, "%s",
            kv(request_id=rid, method=scope.get("method"), path=path, http_status=http_status,
               **fields, duration_ms=duration_s * 1e3))
