"""Progress of a long plan: reported from the solver worker, logged by the HTTP process.

The planner calls its progress hook once per Ipopt iteration (:mod:`solver.budget`). In a
worker, :class:`ProgressReporter` passes on at most one report per ``interval_s`` (the first
once ``interval_s`` has gone by, so a short plan sends none) through
:func:`app.workers.report_progress`; the pool hands each report to the route, which logs it
with the request id (:func:`log_progress`)::

    ... INFO mmplan.progress request_id=4f2a9c1be0d3 event=plan_progress elapsed_s=4.012
    iteration=57 iterations=131 constraint_violation=0.000 seconds_left=51.310 budget_s=120.000

``iteration`` counts the Ipopt iterations of the solve under way, ``iterations`` those of the
whole plan so far (every attempt and coarse level); ``constraint_violation`` is that solve's
largest constraint violation (the constraints' own units: m, rad, ...), ``seconds_left`` what
that solve may still spend (a coarse level gets a share of the budget), ``elapsed_s`` the wall
time since the worker took the job (NLP builds included).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any

from app.logs import kv
from app.workers import report_progress

log = logging.getLogger("mmplan.progress")

DEFAULT_INTERVAL_S = 2.0


class ProgressReporter:
    """The planner's progress hook, passing on one report per ``interval_s`` to ``send``."""

    def __init__(self, interval_s: float, budget_s: float,
                 send: Callable[[dict[str, Any]], None] = report_progress,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.interval_s = float(interval_s)
        self.budget_s = float(budget_s)
        self._send = send
        self._clock = clock
        self._t0 = clock()
        self._next = self._t0 + self.interval_s
        self.iterations = 0  # every attempt's, so far

    def __call__(self, iteration: int, violation: float, seconds_left: float = 0.0) -> None:
        self.iterations += 1
        now = self._clock()
        if now < self._next:
            return
        self._next = now + self.interval_s
        self._send({"elapsed_s": now - self._t0, "iteration": int(iteration),
                    "iterations": self.iterations, "constraint_violation": float(violation),
                    "seconds_left": float(seconds_left), "budget_s": self.budget_s})


def plan_job_with_progress(interval_s: float, *args: Any) -> Any:
    """:func:`app.convert.plan_job` (``args`` as it takes them positionally) with its progress
    reported every ``interval_s`` seconds (0: never); runs inside a solver worker."""
    from app.convert import plan_job  # the worker's import, as plan_job's own

    if interval_s <= 0:
        return plan_job(*args)
    problem = args[0]
    return plan_job(*args, progress=ProgressReporter(interval_s, problem.max_solve_time_s))


def log_progress(request_id: str) -> Callable[[dict[str, Any]], None]:
    """The pool's ``on_progress`` for one request: one log line per report."""
    def on_progress(payload: dict[str, Any]) -> None:
        log.info("%s", kv(request_id=request_id, event="plan_progress", **payload))
    return on_progress
