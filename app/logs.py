"""Plain-text structured logs: one line per event, ``key=value`` pairs after a fixed prefix.

Example::

    2026-12-12T06:40:01.120Z INFO mmplan.http request_id=4f2a9c1be0d3 method=POST path=/plan
    http_status=200 plan_status=solved samples=100 build_time_s=0.512 solve_time_s=0.840
    duration_ms=1391.2
"""

from __future__ import annotations

import logging
import sys
import time


class _Formatter(logging.Formatter):
    converter = time.gmtime

    def formatTime(self, record: logging.LogRecord, datefmt: str | None = None) -> str:  # noqa: N802
        base = time.strftime("%Y-%m-%dT%H:%M:%S", self.converter(record.created))
        return f"{base}.{int(record.msecs):03d}Z"


def configure(level: str = "info") -> None:
    """Send mmplan's (and uvicorn's) logs to stderr as single plain-text lines."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter("%(asctime)s %(levelname)s %(name)s %(message)s"))
    root = logging.getLogger("mmplan")
    root.handlers[:] = [handler]
    root.setLevel(level.upper())
    root.propagate = False
    for name in ("uvicorn", "uvicorn.error"):
        lg = logging.getLogger(name)
        lg.handlers[:] = [handler]
        lg.propagate = False
    # uvicorn's access log duplicates ours (which carries the request id): keep it quiet.
    logging.getLogger("uvicorn.access").disabled = True


def kv(**fields: object) -> str:
    """``key=value`` pairs; values with spaces are quoted, floats get a fixed precision."""
    parts = []
    for key, value in fields.items():
        if value is None:
            continue
        if isinstance(value, float):
            text = f"{value:.3f}"
        else:
            text = str(value)
            if not text or any(c in text for c in " \"=\n"):
                text = '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'
        parts.append(f"{key}={text}")
    return " ".join(parts)
