"""The most recent plans, held by the HTTP process under the ``plan_id`` it hands out.

A plan answered with 200 carries a ``plan_id``. While the server keeps that plan,

- a later request naming it in ``warm_start_plan_id`` is solved from the plan's primal and dual
  values (a re-plan of a nudged or shifted path of the same shape: 5 instead of ~40 Ipopt
  iterations on the seed's paths); whichever worker answers, the data travels with the job;
- ``GET /plans/{plan_id}`` answers the plan's JSON exactly as ``POST /plan`` returned it.

Both parts stay opaque here (pickled warm-start bytes and JSON bytes, both made by the
worker), so the HTTP process never imports the solver nor unpickles anything. Bounded by count
and by bytes (the two parts of a plan together); the least recently used plans go first, and
a plan's two parts always go together.
"""

from __future__ import annotations

import threading
import uuid
from collections import OrderedDict
from typing import NamedTuple


class _Plan(NamedTuple):
    warm_start: bytes
    body: bytes

    @property
    def nbytes(self) -> int:
        return len(self.warm_start) + len(self.body)


class RecentPlans:
    """An LRU of recent plans (warm-start blob and answer body) keyed by plan id."""

    def __init__(self, max_plans: int, max_bytes: int) -> None:
        self.max_plans = max_plans
        self.max_bytes = max_bytes
        self._plans: OrderedDict[str, _Plan] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    @property
    def enabled(self) -> bool:
        """Whether plans are kept at all (both bounds above zero)."""
        return self.max_plans > 0 and self.max_bytes > 0

    @staticmethod
    def new_id() -> str:
        """A fresh, unguessable plan id (32 hex digits)."""
        return uuid.uuid4().hex

    def put(self, plan_id: str, warm_start: bytes, body: bytes) -> None:
        """Keep a plan under ``plan_id``; drops the least recently used past either bound (a
        plan larger than the byte bound on its own is not kept)."""
        plan = _Plan(warm_start, body)
        if plan.nbytes > self.max_bytes or self.max_plans == 0:
            return
        with self._lock:
            old = self._plans.pop(plan_id, None)
            if old is not None:
                self._bytes -= old.nbytes
            self._plans[plan_id] = plan
            self._bytes += plan.nbytes
            while len(self._plans) > self.max_plans or self._bytes > self.max_bytes:
                _, dropped = self._plans.popitem(last=False)
                self._bytes -= dropped.nbytes

    def _get(self, plan_id: str) -> _Plan | None:
        with self._lock:
            plan = self._plans.get(plan_id)
            if plan is not None:
                self._plans.move_to_end(plan_id)
            return plan

    def warm_start(self, plan_id: str) -> bytes | None:
        """The warm-start blob of ``plan_id`` (now the most recently used), or None if unknown
        or gone."""
        plan = self._get(plan_id)
        return None if plan is None else plan.warm_start

    def body(self, plan_id: str) -> bytes | None:
        """The JSON answer of ``plan_id`` (now the most recently used), or None if unknown or
        gone."""
        plan = self._get(plan_id)
        return None if plan is None else plan.body

    def __len__(self) -> int:
        return len(self._plans)

    @property
    def nbytes(self) -> int:
        """Bytes held: warm-start blobs and bodies together."""
        return self._bytes
