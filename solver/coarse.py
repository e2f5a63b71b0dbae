"""Coarse-to-fine: which samples a coarser plan keeps, and that plan resampled onto all of them.

A long trajectory is planned first on every m-th sample; the coarse plan's controls, held and
integrated exactly, start the full solve (``solver.solve``). Arrays in SI units, the world
frame for base poses.
"""

from __future__ import annotations

import numpy as np

from robots.frames import unicycle_step
from solver.guess import Guess
from solver.metrics import ee_poses_world
from solver.problem import PlanningProblem
from solver.tuning import CoarseGrid


def coarse_indices(problem: PlanningProblem, grid: CoarseGrid) -> np.ndarray | None:
    """Sample indices of a coarser grid to plan first, or None to plan ``problem`` directly.

    Coarse-to-fine: a long trajectory is first planned on every m-th sample, and that plan,
    resampled exactly, starts the full solve. Keeps the first and last samples (so a closed
    path stays closed and a fixed start stays first), spreading the others evenly, about every
    m-th sample for the largest factor m in ``grid.factors`` whose coarse step (s) stays within
    ``grid.max_step_s`` (so the coarse plan is a fair copy); None below ``grid.min_intervals``.
    A run-up's or run-out's edges (the first and last tracked samples) are kept too, so the
    coarse plan meets the path at its first time stamp and always tracks something.
    """
    n_intervals = problem.n_intervals
    if n_intervals < grid.min_intervals:
        return None
    h_s = float(np.median(np.diff(problem.t_s)))
    for m in grid.factors:
        if m * h_s <= grid.max_step_s:
            n_coarse = int(np.ceil(n_intervals / m))
            idx = np.round(np.linspace(0, n_intervals, n_coarse + 1)).astype(int)
            tracked = np.flatnonzero(problem.tracked_mask)
            return np.unique(np.concatenate([idx, tracked[[0, -1]]]))
    return None


def from_coarse_plan(problem: PlanningProblem, idx: np.ndarray, q_rad: np.ndarray,
                     qdot_rad_s: np.ndarray, base_pose_world: np.ndarray,
                     qddot_rad_s2: np.ndarray, base_cmd: np.ndarray, winding: int) -> Guess:
    """A guess on ``problem``'s grid from a plan on the samples ``idx`` of it.

    The coarse plan's controls are held over every fine interval inside their coarse interval
    and integrated exactly (double integrator, unicycle arc) from its first state, so the guess
    meets the fine dynamics and passes through every coarse state; only the tracking between
    coarse samples, and the base accelerations at the coarse steps, are left to the solve.
    """
    t = problem.t_s
    N = problem.n_intervals
    n = q_rad.shape[1]
    h = np.diff(t)
    coarse_of = np.searchsorted(idx, np.arange(N), side="right") - 1
    qdd = qddot_rad_s2[:-1][coarse_of]
    cmd = base_cmd[:-1][coarse_of]
    X = np.zeros((N + 1, 2 * n + 3))
    X[0] = np.concatenate([q_rad[0], qdot_rad_s[0], base_pose_world[0]])
    for k in range(N):
        q, qd = X[k, :n], X[k, n:2 * n]
        X[k + 1, :n] = q + qd * h[k] + 0.5 * qdd[k] * h[k] ** 2
        X[k + 1, n:2 * n] = qd + qdd[k] * h[k]
        X[k + 1, 2 * n:] = unicycle_step(X[k, 2 * n:], cmd[k, 0], cmd[k, 1], float(h[k]))
    p_ee, _ = ee_poses_world(problem.robot, X[:, :n], X[:, 2 * n:])
    err = np.linalg.norm(p_ee - problem.positions_world_m, axis=1)
    return Guess(X=X, U=np.hstack([qdd, cmd]), winding=winding, ik_error_m=err)
