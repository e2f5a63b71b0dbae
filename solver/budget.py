"""A plan's time budget: the clock that every strategy of one plan draws on.

The budget bounds plan time, which leaves out one-time NLP builds (reported apart as
``build_time_s``): a request gets the same plan whether or not its shape was built before.
Ipopt's own limits are fixed when a solver is built, while budgets differ per request, so every
built solver carries a :class:`StopCallback` that each solve arms with what is left.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import casadi as ca
import numpy as np

# Called once per Ipopt iteration: (iteration, constraint violation, seconds of budget left).
Progress = Callable[[int, float, float], None]

_MIN_SLICE_S = 1e-3  # a spent budget still lets a solve start (and stop at once)
_G_INDEX = ca.nlpsol_out().index("g")  # the constraint values among the callback's inputs


class Budget:
    """The clock of one plan: started at creation, ``limit_s`` seconds of plan time."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = float(limit_s)
        self._t0 = time.perf_counter()
        self.build_s = 0.0  # one-time NLP builds, not charged to the budget

    def add_build(self, seconds: float) -> None:
        self.build_s += seconds

    def spent_s(self) -> float:
        """Plan time so far (wall time less builds), seconds."""
        return time.perf_counter() - self._t0 - self.build_s

    def left_s(self) -> float:
        """What is left, at least a sliver so that a solve can start and stop at once."""
        return max(self.limit_s - self.spent_s(), _MIN_SLICE_S)

    def share_s(self, fraction: float) -> float:
        """A share of what is left, for a sub-plan (a coarse level, an open path)."""
        return max(fraction * (self.limit_s - self.spent_s()), _MIN_SLICE_S)

    def deadline(self) -> float:
        """The ``time.perf_counter()`` instant the budget runs out (builds so far added)."""
        return self._t0 + self.build_s + self.limit_s

    def spent_share(self) -> float:
        return self.spent_s() / self.limit_s


class StopCallback(ca.Callback):
    """Ipopt iteration callback that stops a solve before its wall-time or iteration budget.

    It stops when the next iteration, as long as the last one, would end past the deadline;
    ``reason`` says which budget stopped it ("time" or "iterations").
    """

    def __init__(self, nx: int, ng: int, np_: int) -> None:
        ca.Callback.__init__(self)
        self._nx, self._ng, self._np = nx, ng, np_
        self.deadline = float("inf")
        self.max_iterations = 10**9
        self.iterations = 0
        self.last = 0.0
        self.step_s = 0.0
        self.reason = ""
        self.progress: Progress | None = None
        self._lbg: np.ndarray | None = None
        self._ubg: np.ndarray | None = None
        self.construct("budget", {})

    def arm(self, budget_s: float, max_iterations: int, progress: Progress | None = None,
            lbg: np.ndarray | None = None, ubg: np.ndarray | None = None) -> None:
        """Set the next solve's deadline and iteration cap; ``progress`` (with the constraint
        bounds, to measure the violation) hears of every iteration."""
        self.progress, self._lbg, self._ubg = progress, lbg, ubg
        now = time.perf_counter()
        self.deadline = now + budget_s
        self.max_iterations = max_iterations
        self.iterations = 0
        self.last = now
        self.step_s = 0.0
        self.reason = ""

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        # Only the constraint values are read (the progress hook's violation): each input
        # declared is copied at every iteration (with x, lam_x and lam_g too, the callback
        # took 1.1 instead of 0.7 ms an iteration at 3000 samples).
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name == "g":
            return ca.Sparsity.dense(self._ng)
        return ca.Sparsity(0, 0)

    def has_eval_buffer(self) -> bool:
        # CasADi hands the inputs and the output over as raw buffers, not as a DM each: the
        # DMs and the constraint values' conversion to NumPy cost 0.1-0.2 ms a call (2098
        # rows; bench/SERVICE.md), more than the rest of the callback.
        return True

    def eval_buffer(self, arg: list, res: list) -> int:
        """One Ipopt iteration: ``arg`` holds a byte buffer per input (None or empty for those
        not declared), ``res[0]`` the flag's 8 bytes, set to 1.0 to stop."""
        res[0].cast("d")[0] = 1.0 if self._stop(arg) else 0.0
        return 0

    def _violation(self, g_buffer: object) -> float:
        """The largest constraint violation (the rows' own units) of the iterate's values."""
        if self._lbg is None or self._ubg is None or not self._ng:
            return 0.0
        g = np.frombuffer(g_buffer, dtype=float)  # type: ignore[call-overload]
        return float(max(np.max(self._lbg - g), np.max(g - self._ubg), 0.0))

    def _stop(self, arg: list) -> bool:
        """Count the iteration, report it, and say whether to stop (setting ``reason``)."""
        now = time.perf_counter()
        self.step_s = now - self.last
        self.last = now
        self.iterations += 1
        if self.progress is not None:
            violation = self._violation(arg[_G_INDEX])
            self.progress(self.iterations, violation, max(self.deadline - now, 0.0))
        if now + self.step_s > self.deadline:
            self.reason = "time"
            return True
        if self.iterations >= self.max_iterations:
            self.reason = "iterations"
            return True
        return False
