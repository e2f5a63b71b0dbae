"""Samples inserted on a request's own interpolant, where a plan strays between its samples.

Between two samples the request's reference is its interpolant: positions linear in time,
orientations by slerp (the shorter way). A plan holds its tolerance at the samples only; on
sparse samples its motion between them (one held acceleration per interval, the base's arcs)
cannot follow the chords: of 186 robustness plans, 28 of the 51 whose samples lie 0.25 s or
more apart strayed beyond twice the tolerance between them, 2 of the 135 on closer samples.
A sample inserted on the interpolant is tracked like the request's own and gives the plan a
knot more there, so :func:`inserted` makes the problem a plan of it follows at those instants
too; or it is a free knot (``knots``): untracked, only a knot more, where a plan's held
accelerations chatter (tracking.knots, Planner._calm). Inserted samples lie exactly on the
interpolant, so the interpolant of the new samples is the request's (its chords split, its
slerps split at their own parameter).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from solver.metrics import interpolated_positions_m, slerped_quats_xyzw
from solver.problem import MIN_SAMPLE_SPACING_S, PlanningProblem


def interpolant_targets(problem: PlanningProblem, t_s: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray | None]:
    """The request's interpolant at times ``t_s`` (within the path): positions (K, 3) in the
    world (m), linear between samples, and quaternions (K, 4, xyzw) by slerp the shorter way
    between the samples either side (None when the request has none)."""
    p = interpolated_positions_m(problem, t_s)
    if problem.orientations_xyzw is None:
        return p, None
    return p, slerped_quats_xyzw(problem, t_s)


def inserted(problem: PlanningProblem, t_insert_s: np.ndarray, knots: bool = False
             ) -> PlanningProblem:
    """``problem`` with samples inserted at the times ``t_insert_s`` (s, each strictly inside
    an interval between samples on the path (tracked or free knots; not a run-up's), at least
    ``MIN_SAMPLE_SPACING_S`` from every other sample) on its interpolant; an inserted sample
    is tracked, or with ``knots`` a free knot (untracked); ``inserted`` marks it (the ones
    ``problem`` marks stay marked). ``problem`` itself when there are none."""
    t_new = np.unique(np.asarray(t_insert_s, dtype=float))
    if t_new.size == 0:
        return problem
    t = problem.t_s
    if t_new[0] <= t[0] or t_new[-1] >= t[-1] or np.any(np.isin(t_new, t)):
        raise ValueError("inserted samples must lie strictly inside the path's intervals")
    p_new, q_new = interpolant_targets(problem, t_new)
    order = np.argsort(np.concatenate([t, t_new]), kind="stable")
    times = np.concatenate([t, t_new])[order]
    if np.min(np.diff(times)) < MIN_SAMPLE_SPACING_S * (1.0 - 1e-6):
        raise ValueError("inserted samples closer than the samples may be")
    positions = np.concatenate([problem.positions_world_m, p_new])[order]
    quats = None
    if q_new is not None:
        assert problem.orientations_xyzw is not None
        quats = np.concatenate([np.asarray(problem.orientations_xyzw, dtype=float),
                                q_new])[order]
    k = np.searchsorted(t, t_new, side="right") - 1  # the interval each one splits
    on_path = problem.followed_mask
    if not np.all(on_path[k] & on_path[k + 1]):
        # Untracked, it would pass for a free knot whose target is a run-up's placeholder.
        raise ValueError("samples may be inserted between samples on the path only")
    tracked_new = np.full(k.size, not knots)
    marks = np.concatenate([problem.inserted_mask, np.ones(t_new.size, dtype=bool)])[order]
    all_tracked = np.concatenate([problem.tracked_mask, tracked_new])[order]
    return dataclasses.replace(
        problem, t_s=times, positions_world_m=positions, orientations_xyzw=quats,
        tracked=None if all_tracked.all() else all_tracked, inserted=marks)


def inserted_at(problem: PlanningProblem) -> np.ndarray | None:
    """(M, 3) where ``problem``'s inserted samples lie: each one's interval of the request's
    own samples (index), the fraction of it, and 1 for a free knot (else 0); None when it
    has none."""
    if problem.inserted is None or not problem.inserted_mask.any():
        return None
    marks = problem.inserted_mask
    t_req, t_ins = problem.t_s[~marks], problem.t_s[marks]
    k = np.searchsorted(t_req, t_ins, side="right") - 1
    return np.column_stack([k, (t_ins - t_req[k]) / (t_req[k + 1] - t_req[k]),
                            problem.knot_mask[marks]]).astype(float)


def inserted_as(problem: PlanningProblem, at: np.ndarray) -> PlanningProblem:
    """``problem`` (a request's samples) with samples inserted where ``at`` (an
    :func:`inserted_at` of another plan) says: the same fractions of the same intervals,
    free knots as knots, whatever its clock. Raises ValueError where they do not fit (an
    interval it lacks)."""
    k = np.asarray(at[:, 0]).astype(int)
    if k.size and (k.min() < 0 or k.max() >= problem.n_intervals):
        raise ValueError("the inserted samples lie in intervals this path does not have")
    t = problem.t_s
    times = t[k] + at[:, 1] * (t[k + 1] - t[k])
    knot = at[:, 2] > 0.5 if at.shape[1] > 2 else np.zeros(k.size, dtype=bool)
    # Knots first: an inserted sample then sees them as on the path, as where it was made.
    return inserted(inserted(problem, times[knot], knots=True), times[~knot])


def midpoint_times(problem: PlanningProblem, intervals: np.ndarray) -> np.ndarray:
    """The midpoints (s) of the intervals ``intervals`` (N,) marks, but those whose halves
    would be shorter than ``MIN_SAMPLE_SPACING_S``."""
    t = problem.t_s
    h = np.diff(t)
    keep = np.asarray(intervals, dtype=bool) & (h >= 2.0 * MIN_SAMPLE_SPACING_S * (1 - 1e-6))
    return t[:-1][keep] + 0.5 * h[keep]


def split_times(problem: PlanningProblem, parts: np.ndarray) -> np.ndarray:
    """The times (s) that split interval k of ``problem`` into ``parts[k]`` equal ones (1:
    none), fewer where they would come closer than ``MIN_SAMPLE_SPACING_S``."""
    t = problem.t_s
    h = np.diff(t)
    parts = np.minimum(np.asarray(parts, dtype=int),
                       np.maximum(1, np.floor(h / MIN_SAMPLE_SPACING_S * (1 + 1e-6)).astype(int)))
    out = [t[k] + h[k] * np.arange(1, m) / m for k, m in enumerate(parts) if m > 1]
    return np.concatenate(out) if out else np.zeros(0)


def parts_for(ratio_by_interval: np.ndarray, straying: np.ndarray, max_parts: int
              ) -> np.ndarray:
    """How many parts (N,) to split each interval into: 1 where it does not stray
    (``straying`` False), else about the square root of twice its error over the tolerance
    (``ratio_by_interval``), at least 2 and at most ``max_parts``. Why the root: the error
    between knots of a held acceleration grows with the step squared; measured on the
    robustness plans it fell more slowly (16.1 -> 7.8 -> 2.2 times the tolerance on 089's
    ellipse at 0.43, 0.22 and 0.09 s), so a second round may split again."""
    want = np.ceil(np.sqrt(2.0 * np.maximum(ratio_by_interval, 0.0))).astype(int)
    return np.where(straying, np.clip(want, 2, max_parts), 1)
