"""The generator's honesty with collision avoidance: no reachable case below the collision-aware
envelope, fixed starts clear of the robot itself, table paths within reach of one edge."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from evaluation.clearance import ClearanceChecker
from evaluation.generate import (
    COLLISION_AWARE_LOWEST_M,
    TABLE_REACH_M,
    Case,
    generate_case,
    generate_cases,
    start_clear,
)
from solver.problem import OrientationMode

ROBOT = "ur5e_mir100"
SAVED = Path(__file__).resolve().parents[2] / "bench" / "cases"


def test_plain_paths_stay_above_the_lowest_height_the_arm_reaches_clear_of_its_base() -> None:
    # the suite before this floor had wall and floor paths from 0.30 m (e.g. 005, 013, 020)
    cases = [c for c in generate_cases(60, seed=0, scene_fraction=0.0) if c.expect == "reachable"]
    lowest = {c.case_id: float(c.positions_world_m[:, 2].min()) for c in cases}
    assert min(lowest.values()) >= COLLISION_AWARE_LOWEST_M - 1e-9
    assert COLLISION_AWARE_LOWEST_M >= 0.331 + 0.015  # the tool-down floor (ROBUSTNESS.md)
    assert min(lowest.values()) < COLLISION_AWARE_LOWEST_M + 0.01  # the floor is used


def test_start_clear_rejects_a_start_folded_into_itself() -> None:
    # 004-floor_spline as first generated: upper arm and wrist_2 overlap by 27 mm
    start = Case.load(SAVED / "004-floor_spline.json").start
    assert start is not None and start.q_rad is not None
    assert not start_clear(ROBOT, np.array(start.base_pose_world), np.array(start.q_rad))
    nominal = (1.5707963267948966, -2.2, 1.9, 0.3, 1.5707963267948966, 0.0)
    assert start_clear(ROBOT, np.zeros(3), np.array(nominal))


@pytest.mark.parametrize("seed", [4, 15, 20, 23, 37, 43])
def test_fixed_start_joints_keep_the_requested_clearance_by_the_exact_shapes(seed: int) -> None:
    # Before the check these seeds drew fixed start joints in collision: the forearm 13-23 cm
    # inside the top module (15, 20, 23, 37), wrist_2 by 19 mm (43); seed 4 is the suite's 004.
    case = generate_case(seed, fixed_start=None if seed == 4 else True)
    if case.start is None:
        assert "clear of the robot itself" in case.params["fixed_start"]
        return
    if case.start.q_rad is None:
        return
    res = ClearanceChecker(ROBOT).check_states(
        np.zeros(1), np.array([case.start.q_rad]), np.array([case.start.base_pose_world]),
        clearance_m=0.02, self_clearance_m=0.0)
    assert res.ok, res.violations[:3]


@pytest.mark.parametrize("seed", range(6))
def test_a_table_top_path_stays_within_reach_of_its_working_edge(seed: int) -> None:
    case = generate_case(seed, kind="table_top", n_samples=80)
    (table,) = case.environment["obstacles"]
    c, s = math.cos(table["yaw"]), math.sin(table["yaw"])
    rel = case.positions_world_m[:, :2] - np.asarray(table["center"][:2])
    local_y = -s * rel[:, 0] + c * rel[:, 1]
    edge_y = case.params["working_edge"] * table["size"][1] / 2
    depth = np.abs(edge_y - local_y)  # inwards from the working edge
    assert np.all(depth <= TABLE_REACH_M + 1e-3)  # the request rounds the table to 0.1 mm
    assert np.all(depth >= 0.06 - 1e-3)


@pytest.mark.parametrize("seed", range(8))
def test_a_closed_table_path_in_full_mode_keeps_one_tool_yaw(seed: int) -> None:
    # the base works from one side and cannot wind round the loop with the tool
    case = generate_case(seed, kind="table_top", n_samples=60, orientation="full")
    if not case.closed:
        return
    q = case.orientations_xyzw
    assert q is not None and case.orientation is OrientationMode.FULL
    assert np.allclose(np.abs(q @ q[0]), 1.0, atol=1e-9)


def test_half_the_fixed_starts_face_across_the_path_and_still_reach_its_first_target() -> None:
    cases = [generate_case(seed, fixed_start=True, n_samples=60) for seed in range(16)]
    started = [c for c in cases if c.start is not None]
    across = [c for c in started if c.params["fixed_start_across"]]
    assert 0.25 * len(started) <= len(across) <= 0.75 * len(started)
    for c in across:
        assert 45.0 <= abs(c.params["fixed_start_heading_to_path_deg"]) <= 180.0
        pose = np.array(c.start.base_pose_world)
        assert np.hypot(*(pose[:2] - c.positions_world_m[0, :2])) <= 0.8
