"""How a path is run: laps of a closed path, a run-up from rest, a run-out to rest.

A request's path is its samples; a robot runs more: it starts where it stands, at rest, gets
onto the path by its first time stamp, may go round a closed path several times, and stops.
:func:`scheduled` turns a problem and a :class:`Schedule` into the one problem the planner
solves: the laps' samples one after another, and untracked samples before and after them
(spaced like the path's own) on which the end effector is free and every limit and clearance
still holds, from rest to rest (``Boundary.REST``). Time stamps keep the request's clock: a
run-up's samples come before its first time stamp.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from solver.problem import (
    MIN_SAMPLE_SPACING_S,
    Boundary,
    PlanningProblem,
    ProblemError,
    TrackingMode,
)

MAX_LAPS = 100
MIN_PADDING_S = 1e-3  # a run-up or run-out shorter than this is refused (0: none)


@dataclass(frozen=True)
class Schedule:
    """``laps`` rounds of a cyclic path (1: once), ``approach_s`` seconds of run-up from rest
    before its first sample, ``run_out_s`` seconds of run-out to rest after its last."""

    laps: int = 1
    approach_s: float = 0.0
    run_out_s: float = 0.0

    def check(self, problem: PlanningProblem) -> None:
        if not 1 <= self.laps <= MAX_LAPS:
            raise ProblemError("laps", f"must be in [1, {MAX_LAPS}], got {self.laps}")
        if self.laps > 1 and not problem.cyclic:
            raise ProblemError("laps", "more than one lap needs a cyclic (closed) path")
        for name in ("approach_s", "run_out_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 600.0):
                raise ProblemError(name, f"must be in [0, 600] s, got {value}")
            if 0.0 < value < MIN_PADDING_S:
                # Under 0.1 ms its one sample would sit closer to the path's than samples
                # may; up to a millisecond it is no run-up a robot could use.
                raise ProblemError(name, f"must be 0 or at least {MIN_PADDING_S * 1e3:g} ms, "
                                   f"got {value:g} s")
        padded = "approach_s" if self.approach_s > 0 else "run_out_s" if self.run_out_s > 0 \
            else ""
        if padded and problem.tracking.mode is TrackingMode.WEIGHTED:
            raise ProblemError(padded, "a run-up or run-out needs tracking.mode 'exact' (the "
                               "weighted cost would pull the tool to the path's end there)")
        if padded and problem.boundary is Boundary.FREE \
                and not problem.cyclic:
            # Not silently changed to rest: the user asked for moving ends.
            raise ProblemError("boundary", "a run-up or run-out plans from rest to rest: "
                               "'free' cannot be combined with approach_s or run_out_s")

    def n_samples(self, problem: PlanningProblem) -> int:
        """How many samples the scheduled problem has (counted, not built)."""
        step = _step_s(problem)
        return (self.laps * (problem.t_s.size - 1) + 1 + _padding_count(self.approach_s, step)
                + _padding_count(self.run_out_s, step))

    @property
    def is_plain(self) -> bool:
        return self.laps == 1 and self.approach_s == 0.0 and self.run_out_s == 0.0


def _laps(problem: PlanningProblem, laps: int) -> tuple[np.ndarray, np.ndarray,
                                                        np.ndarray | None]:
    """Times, positions and orientations of ``laps`` rounds (each lap's first sample, equal to
    the previous lap's last, is not repeated)."""
    t, p, o = problem.t_s, problem.positions_world_m, problem.orientations_xyzw
    period = t[-1] - t[0]
    ts = [t] + [t[1:] + k * period for k in range(1, laps)]
    ps = [p] + [p[1:]] * (laps - 1)
    os_ = None if o is None else np.concatenate([o] + [o[1:]] * (laps - 1))
    return np.concatenate(ts), np.concatenate(ps), os_


def _step_s(problem: PlanningProblem) -> float:
    """The spacing (s) of a run-up's and a run-out's samples: the path's median step."""
    return float(np.median(np.diff(problem.t_s)))


def _padding_count(duration_s: float, step_s: float) -> int:
    """How many untracked samples cover ``duration_s`` at about ``step_s``, never closer than
    samples may be (a path on 0.1 ms steps)."""
    if duration_s <= 0:
        return 0
    return max(1, min(int(np.ceil(duration_s / step_s)),
                      int(np.floor(duration_s / MIN_SAMPLE_SPACING_S))))


def _padding(duration_s: float, step_s: float) -> np.ndarray:
    """Offsets (s) of untracked samples covering ``duration_s`` at about ``step_s``."""
    n = _padding_count(duration_s, step_s)
    return np.linspace(duration_s / n, duration_s, n) if n else np.zeros(0)


def scheduled(problem: PlanningProblem, schedule: Schedule) -> PlanningProblem:
    """The problem the planner solves for ``problem`` (a request's: nothing inserted) run as
    ``schedule`` says."""
    schedule.check(problem)
    if problem.inserted is not None:  # its laps would carry their flags without their marks
        raise ValueError("a schedule applies to a request's own samples, none inserted")
    if schedule.is_plain:
        return problem
    t, p, o = _laps(problem, schedule.laps)
    step = _step_s(problem)
    before = t[0] - _padding(schedule.approach_s, step)[::-1]
    after = t[-1] + _padding(schedule.run_out_s, step)
    n_b, n_a = before.size, after.size
    times = np.concatenate([before, t, after])
    positions = np.concatenate([np.repeat(p[:1], n_b, 0), p, np.repeat(p[-1:], n_a, 0)])
    orientations = None if o is None else np.concatenate(
        [np.repeat(o[:1], n_b, 0), o, np.repeat(o[-1:], n_a, 0)])
    mask = problem.tracked_mask  # a lap keeps the path's own untracked samples
    laps_mask = np.concatenate([mask] + [mask[1:]] * (schedule.laps - 1))
    tracked = np.concatenate([np.zeros(n_b, bool), laps_mask, np.zeros(n_a, bool)])
    # A run-up or run-out makes the plan an open one from rest to rest; laps alone stay cyclic.
    cyclic = problem.cyclic and n_b == 0 and n_a == 0
    return dataclasses.replace(
        problem, t_s=times, positions_world_m=positions, orientations_xyzw=orientations,
        cyclic=cyclic, boundary=Boundary.REST if not cyclic else problem.boundary,
        tracked=tracked, inserted=None)
