"""Recent plans' warm-start data, held by the HTTP process under the ``plan_id`` it hands out.

A plan answered with 200 carries a ``plan_id``; a later request naming it in
``warm_start_plan_id`` is solved from that plan's primal and dual values (a re-plan of a nudged
or shifted path of the same shape: 5 instead of ~40 Ipopt iterations on the seed's paths).
Whichever worker answers, the data travels with the job. It stays opaque here (pickled bytes
made by the worker), so the HTTP process never imports the solver. Bounded by count and bytes;
the least recently used plans go first.
"""

from __future__ import annotations

import threading
import uuid
from collections import OrderedDict


class WarmStartStore:
    """An LRU of opaque warm-start blobs keyed by plan id."""

    def __init__(self, max_plans: int, max_bytes: int) -> None:
        self.max_plans = max_plans
        self.max_bytes = max_bytes
        self._blobs: OrderedDict[str, bytes] = OrderedDict()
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

    def put(self, plan_id: str, blob: bytes) -> None:
        """Keep ``blob`` under ``plan_id``; drops the oldest past either bound."""
        if len(blob) > self.max_bytes or self.max_plans == 0:
            return
        with self._lock:
            old = self._blobs.pop(plan_id, None)
            if old is not None:
                self._bytes -= len(old)
            self._blobs[plan_id] = blob
            self._bytes += len(blob)
            while len(self._blobs) > self.max_plans or self._bytes > self.max_bytes:
                _, dropped = self._blobs.popitem(last=False)
                self._bytes -= len(dropped)

    def get(self, plan_id: str) -> bytes | None:
        """The blob of ``plan_id`` (now the most recently used), or None if unknown or gone."""
        with self._lock:
            blob = self._blobs.get(plan_id)
            if blob is not None:
                self._blobs.move_to_end(plan_id)
            return blob

    def __len__(self) -> int:
        return len(self._blobs)

    @property
    def nbytes(self) -> int:
        return self._bytes
