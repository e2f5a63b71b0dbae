"""Test-only jobs for the solver worker pool: they sleep, hang, crash or tell their pid.

Not reachable over HTTP. Workers are started with ``spawn``: a job travels by reference (module
and name), so a worker imports this module itself, as ``worker_jobs``. It can, because a
spawned process gets the parent's ``sys.path``, where pytest put this folder (``rootdir``-style
test modules without ``__init__.py``).
"""

from __future__ import annotations

import os
import time


def sleep_job(seconds: float) -> float:
    """Sleep ``seconds`` (a hang, past a short timeout) and return them."""
    time.sleep(seconds)
    return seconds


def crash_job() -> None:
    """Exit the worker process at once with code 3, as a crash would."""
    os._exit(3)


def pid_job() -> int:
    """The worker's process id."""
    return os.getpid()


def progress_job(reports: int) -> int:
    """Report progress ``reports`` times (payload: the report's index), then answer it."""
    from app.workers import report_progress

    for i in range(reports):
        report_progress({"index": i})
    return reports
