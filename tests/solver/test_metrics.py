"""The dense metrics of a returned plan: evaluated window by window, they are the figures of
the whole plan at once (the windows only bound the memory)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import PlanningProblem
from solver.metrics import dense_metrics
from solver.solve import Planner
from solver.trajectories import ellipse


@pytest.fixture(scope="module")
def planned():
    t, p, o = ellipse(n_samples=60)
    problem = PlanningProblem(t, p, o, cyclic=True)
    result = Planner().plan(problem)
    assert result.success, result.message
    tr = result.trajectory
    return problem, result, (tr.q_rad, tr.qdot_rad_s, tr.qddot_rad_s2, tr.base_pose_world,
                             tr.base_cmd)


@pytest.mark.parametrize("window", [1, 7, 59])
def test_windowed_dense_metrics_equal_the_whole_plans(planned, window):
    problem, _, rows = planned
    whole = dense_metrics(problem, *rows, window=10**6)
    assert dense_metrics(problem, *rows, window=window) == whole


def test_returned_plan_carries_the_dense_metrics(planned):
    problem, result, rows = planned
    d = dense_metrics(problem, *rows)
    m = result.metrics
    assert d.clearance_min_m is not None and d.clearance_pair
    assert (m.clearance_min_m, m.clearance_pair, m.clearance_t_s) == (
        d.clearance_min_m, d.clearance_pair, d.clearance_t_s)
    assert m.position_error_between_max_m == d.position_error_between_max_m
    assert m.orientation_error_between_max_deg == d.orientation_error_between_max_deg


def test_windows_leave_untracked_samples_out_of_the_tracking_errors(planned):
    problem, _, rows = planned
    # The same motion judged against a path 5 cm off over its first 20 samples, which are
    # marked untracked: only the tracked stretch counts, in every window.
    p = problem.positions_world_m.copy()
    p[:20, 2] += 0.05
    tracked = np.arange(problem.t_s.size) >= 20
    moved = dataclasses.replace(problem, positions_world_m=p, tracked=tracked, cyclic=False)
    whole = dense_metrics(moved, *rows, window=10**6)
    assert dense_metrics(moved, *rows, window=6) == whole
    assert whole.position_error_between_max_m < 0.01
