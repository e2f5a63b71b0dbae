"""Corners of the reference that the tool cannot round within the tolerance between samples.

Between samples the request's reference is its interpolant: straight chords from sample to
sample. Where the chords' velocity changes by dv at a sample, a tool accelerating at a rounds
that corner about dv^2 / (8 a) away from it, so holding the tolerance e there takes
a >= dv^2 / (8 e). Compared with a rough bound on what the tool can do (the base's
acceleration limit plus the fastest joint's at the arm's full reach, which no posture gives
at once), a corner that needs a good share of it cannot be held: tracking between samples is
then left to the samples either side of it, and the plan says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.problem import PlanningProblem

# The share of the tool's acceleration bound a corner may need and still be held between
# samples. The bound adds the base's limit and the fastest joint's at full reach, which no
# posture reaches at once: the seed triangle's 113-degree corner (t = 5.455 s) needs 0.55 of
# it, and no plan holds twice the tolerance at the midpoints beside it (the triangle plans in
# 128 iterations with all three corners free, fails with that one held).
CORNER_ACCEL_SHARE = 0.25


def tool_accel_bound_m_s2(problem: PlanningProblem, arm_factor: float = 1.0) -> float:
    """A rough bound on the tool's acceleration (m/s^2): the base's limit plus the fastest
    joint's at the arm's reach, that part times ``arm_factor`` (2: generous)."""
    lim = problem.limits
    assert lim is not None
    return float(lim.v_accel_max_m_s2 + problem.robot.reach_bound_m()
                 * float(np.max(lim.qddot_max_rad_s2)) * arm_factor)


@dataclass(frozen=True)
class Corners:
    """Samples where the reference turns too sharply to be held between samples."""

    samples: np.ndarray  # sample indices (a closed path's first sample stands for its last)
    t_s: np.ndarray  # their time stamps (s)
    need_m_s2: np.ndarray  # the tool acceleration each takes within the tolerance (m/s^2)
    cap_m_s2: float  # the rough bound on the tool's acceleration it is compared with

    def _sides(self, n_intervals: int) -> tuple[np.ndarray, np.ndarray]:
        """Each corner's intervals before and after it: a corner is a sample 1 .. N-1, or a
        closed path's first, whose interval before is its last."""
        k = self.samples
        return (k - 1) % n_intervals, k

    def strayed(self, ratio_by_interval: np.ndarray, factor: float) -> Corners:
        """The corners beside which (either interval) ``ratio_by_interval`` (N,), a plan's
        error between samples over the tolerance, exceeds ``factor``."""
        before, after = self._sides(ratio_by_interval.size)
        keep = np.maximum(ratio_by_interval[before], ratio_by_interval[after]) > factor
        return Corners(self.samples[keep], self.t_s[keep], self.need_m_s2[keep], self.cap_m_s2)

    def interval_mask(self, n_intervals: int) -> np.ndarray:
        """(N,) True on the intervals either side of a corner (a closed path's first sample's
        are its first and last)."""
        mask = np.zeros(n_intervals, dtype=bool)
        for side in self._sides(n_intervals):
            mask[side] = True
        return mask


def sharp_corners(problem: PlanningProblem, share: float = CORNER_ACCEL_SHARE) -> Corners:
    """The samples where rounding the chords' corner within the position tolerance takes more
    than ``share`` of :func:`tool_accel_bound_m_s2`, both chords between followed samples
    (none for fewer than 3 samples); a closed path's first sample is a corner between its
    last chord and its first."""
    t, p = problem.t_s, problem.positions_world_m
    cap = tool_accel_bound_m_s2(problem)
    if t.size < 3:
        return Corners(np.zeros(0, dtype=int), np.zeros(0), np.zeros(0), cap)
    vel = np.diff(p, axis=0) / np.diff(t)[:, None]
    if problem.cyclic:
        vel = np.vstack([vel[-1:], vel])
        samples = np.arange(t.size - 1)
    else:
        samples = np.arange(1, t.size - 1)
    dv = np.linalg.norm(np.diff(vel, axis=0), axis=1)
    # Both chords followed: a run-up's or run-out's samples repeat the path's end, and the
    # chord into it from a sample that is not followed turns nothing that is tracked (a free
    # knot lies on the chords: followed).
    tracked = problem.followed_mask
    before = np.where(samples == 0, t.size - 2, samples - 1)  # a closed path's wraps
    followed = tracked[before] & tracked[samples] & tracked[samples + 1]
    need = np.where(followed, dv ** 2 / (8.0 * problem.tracking.position_tolerance_m), 0.0)
    sharp = need > share * cap
    return Corners(samples[sharp], t[samples[sharp]], need[sharp], cap)
