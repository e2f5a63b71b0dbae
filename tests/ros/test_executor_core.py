"""The executor node's logic without ROS (ros/mmplan_executor.py imports rospy only in its shell):
which base command is due when, how the request's start is filled, which goal goes out."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "ros" / "mmplan_executor.py"
_spec = importlib.util.spec_from_file_location("mmplan_executor", _PATH)
ex = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ex)


def _cmd(t_s: float, v: float, omega: float) -> dict:
    ns = round(t_s * 1e9)
    return {"time_from_start": {"sec": ns // 10**9, "nanosec": ns % 10**9},
            "twist": {"linear": {"x": v, "y": 0.0, "z": 0.0},
                      "angular": {"x": 0.0, "y": 0.0, "z": omega}}}


SCHEDULE = ex.BaseSchedule([_cmd(0.0, 0.1, 0.0), _cmd(0.2, 0.2, -0.1), _cmd(0.4, 0.0, 0.3)])


@pytest.mark.parametrize(("elapsed_s", "expected"), [
    (-0.01, (0.0, 0.0)),          # before T0: nothing is due yet
    (0.0, (0.1, 0.0)), (0.199999, (0.1, 0.0)),
    (0.2, (0.2, -0.1)),           # a command is due at its own time_from_start
    (0.39, (0.2, -0.1)), (0.4, (0.0, 0.3)), (5.0, (0.0, 0.3))])
def test_command_at_is_the_latest_command_due(elapsed_s, expected):
    assert SCHEDULE.command_at(elapsed_s) == expected


def test_ticks_run_from_t0_through_the_last_command_at_the_rate():
    ticks = SCHEDULE.tick_times(50.0)
    assert ticks[0] == 0.0 and ticks[-1] == pytest.approx(0.4)
    assert all(0 < b - a <= 0.02 + 1e-12 for a, b in zip(ticks, ticks[1:], strict=False))


def test_every_command_gets_a_tick_at_its_own_time_off_the_rate_grid():
    schedule = ex.BaseSchedule([_cmd(0.0, 0.1, 0.0), _cmd(0.205, 0.2, 0.0),
                                _cmd(0.41, 0.3, 0.0)])
    ticks = schedule.tick_times(50.0)
    assert schedule.t_s[1] in ticks and ticks[-1] == schedule.t_s[-1]
    assert ticks[-2] == pytest.approx(0.4)
    assert schedule.command_at(ticks[-1]) == (0.3, 0.0)


def test_a_stream_on_the_rate_grid_gets_one_tick_per_instant():
    # the answer's base commands are entries on the 50 Hz grid (time_from_start in ns)
    entries = [_cmd(k * 0.02, 0.01 * k, 0.0) for k in (0, 3, 4, 5, 7, 10, 33)]
    ticks = ex.BaseSchedule(entries).tick_times(50.0)
    assert len(ticks) == 34 and ticks[0] == 0.0
    assert all(0.02 - 1e-9 < b - a < 0.02 + 1e-9 for a, b in zip(ticks, ticks[1:], strict=False))


def test_an_empty_plan_has_no_schedule():
    with pytest.raises(ex.ExecutorError) as err:
        ex.BaseSchedule([])
    assert err.value.exit_code == ex.EXIT_PLAN_FAILED


def test_joint_state_is_read_by_name_with_the_prefix():
    names = ["ur_wrist_3_joint", "gripper", "ur_shoulder_pan_joint", "ur_shoulder_lift_joint",
             "ur_elbow_joint", "ur_wrist_1_joint", "ur_wrist_2_joint"]
    q = ex.arm_positions_by_name(names, [6.0, 9.0, 1.0, 2.0, 3.0, 4.0, 5.0], "ur_")
    assert q == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_a_joint_state_without_a_ur_joint_is_an_error_naming_it():
    with pytest.raises(ex.ExecutorError, match="elbow_joint") as err:
        ex.arm_positions_by_name(["shoulder_pan_joint"], [0.0])
    assert err.value.exit_code == ex.EXIT_NO_ROBOT


def test_fill_start_keeps_the_request_and_sets_joints_and_base():
    request = {"trajectory": {"times": [0, 1]}, "start": {"base": [9, 9, 9]}}
    filled = ex.fill_start(request, [0.1] * 6, (1.0, 2.0, 0.5))
    assert filled["start"] == {"joints": [0.1] * 6, "base": [1.0, 2.0, 0.5]}
    assert request["start"] == {"base": [9, 9, 9]}, "the caller's request is not changed"


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi - 1e-6])
def test_yaw_from_a_z_rotation_quaternion(yaw):
    assert ex.yaw_from_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == \
        pytest.approx(yaw, abs=1e-12)


def _plan(goal: dict | None = None) -> dict:
    traj = {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "joint_names": list(ex.UR_JOINTS), "points": []}
    ros = {"joint_trajectory": traj, "base_commands": []}
    if goal is not None:
        ros["follow_joint_trajectory_goal"] = goal
    return {"ros": ros}


def test_goal_without_tolerances_gets_the_ur_drivers():
    goal = ex.goal_from_plan(_plan())
    assert [t["position"] for t in goal["path_tolerance"]] == [0.2] * 6
    assert [t["position"] for t in goal["goal_tolerance"]] == [0.1] * 6
    assert goal["goal_time_tolerance"] == {"sec": 0, "nanosec": 600_000_000}


def test_the_answers_own_goal_is_preferred_and_prefixed():
    own = {"trajectory": {"joint_names": ["a", "ur_b"], "points": []},
           "path_tolerance": [{"name": "a", "position": 0.05, "velocity": 0.0,
                               "acceleration": 0.0}],
           "goal_tolerance": [], "goal_time_tolerance": {"sec": 1, "nanosec": 0}}
    goal = ex.goal_from_plan(_plan(own), joint_prefix="ur_")
    assert goal["trajectory"]["joint_names"] == ["ur_a", "ur_b"]
    # the answer's own tolerance values, on the prefixed names the controller knows
    assert goal["path_tolerance"] == [{**own["path_tolerance"][0], "name": "ur_a"}]
    assert goal["goal_time_tolerance"] == {"sec": 1, "nanosec": 0}
    assert [t["name"] for t in goal["goal_tolerance"]] == ["ur_a", "ur_b"]


def test_planned_base_path_is_timed_from_the_first_sample():
    plan = {"times": [2.0, 2.5], "base": {"poses": [[0, 0, 0], [1, 2, 0.3]]}}
    assert ex.planned_base_path(plan) == [(0.0, 0.0, 0.0, 0.0), (0.5, 1.0, 2.0, 0.3)]


def _point(t_s: float, speed_rad_s: float = 0.0) -> dict:
    return {**_cmd(t_s, 0.0, 0.0), "positions": [0.0] * 6, "velocities": [speed_rad_s] * 6}


@pytest.mark.parametrize(("arm_end_s", "expected_s"), [(8.0, 8.0 + 0.6 + 5.0),
                                                       (0.2, 0.4 + 0.6 + 5.0)])
def test_the_goal_is_awaited_past_the_later_of_the_arms_and_the_bases_end(arm_end_s,
                                                                           expected_s):
    # SCHEDULE's last command is at 0.4 s; a base that stands still early sends no more.
    goal = ex.goal_from_plan({"ros": {"joint_trajectory": {
        "joint_names": list(ex.UR_JOINTS), "points": [_point(0.0), _point(arm_end_s)]}}})
    assert ex.result_wait_s(goal, SCHEDULE) == pytest.approx(expected_s)


def test_moving_ends_names_the_end_that_moves():
    def plan(first: float, last: float, v_first: float) -> dict:
        return {"ros": {"joint_trajectory": {"points": [_point(0.0, first), _point(1.0, last)]},
                        "base_commands": [_cmd(0.0, v_first, 0.0), _cmd(1.0, 0.3, 0.0)]}}

    assert ex.moving_ends(plan(0.0, 0.0, 0.0)) == []   # the base's last command is followed
    (first,) = ex.moving_ends(plan(0.0, 0.0, 0.1))       # by a zero Twist in any case
    assert first.startswith("the first point moves") and "base command 0.1" in first
    (last,) = ex.moving_ends(plan(0.0, -0.2, 0.0))
    assert last.startswith("the last point moves") and "0.2 rad/s" in last


@pytest.mark.parametrize(("factor", "stops"), [(None, False), (1.0, False), (0.9995, False),
                                               (0.99, True), (0.0, True)])
def test_speed_scaling_under_100_percent_is_a_reason_to_stop(factor, stops):
    assert bool(ex.speed_scaling_problem(factor)) == stops
