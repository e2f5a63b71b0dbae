"""The dense metrics of a returned plan: evaluated window by window, they are the figures of
the whole plan at once (the windows only bound the memory)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from evaluation.controller import acceleration_sign_flip_run
from solver import PlanningProblem
from solver.metrics import chattering_intervals, dense_metrics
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
    part = dense_metrics(problem, *rows, window=window)
    assert part == whole
    assert np.array_equal(part.between_ratio_by_interval, whole.between_ratio_by_interval)
    assert whole.between_ratio_by_interval.shape == (problem.n_intervals,)
    assert whole.between_ratio_by_interval.max() == pytest.approx(max(
        whole.position_error_between_max_m / problem.tracking.position_tolerance_m,
        whole.orientation_error_between_max_deg / problem.tracking.orientation_tolerance_deg))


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


def test_batched_manipulability_equals_pinocchios_posture_by_posture():
    from robots.model import load_robot
    from solver.metrics import manipulabilities

    kin = load_robot("ur5e_mir100")
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (40, kin.n_joints))
    q[0, 4] = 0.0  # the wrist singularity: 0 (both ~1e-10: the square root of a rounded 0)
    expected = [kin.manipulability(x) for x in q]
    assert manipulabilities(kin, q) == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_batched_end_effector_poses_equal_pinocchios_forward_kinematics():
    from robots.model import load_robot
    from solver.metrics import ee_poses_world

    kin = load_robot("ur5e_mir100")
    rng = np.random.default_rng(4)
    q = rng.uniform(-np.pi, np.pi, (25, kin.n_joints))
    base = rng.uniform(-3.0, 3.0, (25, 3))
    p, R = ee_poses_world(kin, q, base)
    for k in range(25):
        p_k, R_k = kin.ee_world(q[k], base[k])
        np.testing.assert_allclose(p[k], p_k, atol=1e-12)
        np.testing.assert_allclose(R[k], R_k, atol=1e-12)


def test_target_slerp_equals_scipys_the_shorter_way_and_clipped_to_the_path():
    from scipy.spatial.transform import Rotation, Slerp

    from solver.metrics import _slerped_targets

    t, p, o = ellipse(n_samples=12)
    o = o.copy()
    o[5] *= -1.0  # the same rotation, the other sign: slerp must still take the short way
    problem = PlanningProblem(t, p, o, cyclic=False)
    t_q = np.linspace(t[0] - 1.0, t[-1] + 1.0, 400)
    ref = Slerp(t, Rotation.from_quat(o))(np.clip(t_q, t[0], t[-1])).as_matrix()
    np.testing.assert_allclose(_slerped_targets(problem, t_q), ref, atol=1e-12)


def test_chatter_is_the_intervals_of_long_runs_of_sign_flips_above_the_floor() -> None:
    qdd = np.zeros((21, 2))
    qdd[2:9, 0] = 0.5 * (-1.0) ** np.arange(7)  # 6 flips: intervals 2..8
    qdd[12:15, 1] = [1.0, -1.0, 1.0]  # 2 flips: too short a run
    qdd[16:20, 1] = [0.05, -0.05, 0.05, -0.05]  # below the floor
    chatter, longest = chattering_intervals(qdd, 4, 0.1)
    assert longest == 6 == acceleration_sign_flip_run(qdd)
    np.testing.assert_array_equal(np.flatnonzero(chatter), np.arange(2, 9))
    assert not chattering_intervals(qdd, 7, 0.1)[0].any()
    assert chattering_intervals(qdd, 2, 0.1)[0][12:15].all()


def test_a_closed_paths_chatter_runs_on_round_its_wrap() -> None:
    qdd = np.zeros((21, 1))
    qdd[[17, 18, 19, 0, 1, 2], 0] = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    qdd[20] = qdd[0]
    assert chattering_intervals(qdd, 4, 0.1)[1] == 2  # open: two runs of 2
    chatter, longest = chattering_intervals(qdd, 4, 0.1, cyclic=True)
    assert longest == 5
    np.testing.assert_array_equal(np.flatnonzero(chatter), [0, 1, 2, 17, 18, 19])
    every = np.array([[(-1.0) ** k] for k in range(21)])  # 20 intervals, all alternating
    assert chattering_intervals(every, 4, 0.1, cyclic=True)[1] == 20
