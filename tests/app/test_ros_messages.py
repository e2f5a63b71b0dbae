"""The plan's ROS messages as the drivers take them (``app.convert.ros_messages``): trajectory
points the JointTrajectoryController reproduces exactly, the request's joint prefix on every
joint name, the drivers' frame names, the world frame on every pose and path, stamped base
commands, and the FollowJointTrajectory goal with the UR driver's tolerances."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from app.convert import (
    RosOptions,
    base_frame,
    request_to_problem,
    ros_messages,
    ros_options,
    ros_time,
)
from app.examples import example
from app.schemas import PlanRequest, PlanResponse, RosPlan
from evaluation.controller import (
    controller_sample,
    dense_times,
    motion_from_answer,
    plan_own_sample,
)
from robots.spec import get_robot
from solver.result import PlanResult
from solver.solve import plan

SPEC = get_robot("ur5e_mir100")
PREFIX = "ur_"


def _secs(d: dict[str, int]) -> float:
    return d["sec"] + d["nanosec"] * 1e-9


@pytest.fixture(scope="module")
def result() -> PlanResult:
    """The seed's ellipse (cyclic, 100 samples over 20 s), planned in-process."""
    req = PlanRequest.model_validate(example("ellipse"))
    res = plan(request_to_problem(req, max_samples=20000, max_solve_time_s=120))
    assert res.success, res.message
    return res


@pytest.fixture(scope="module")
def ros(result) -> dict[str, Any]:
    """The messages with a tf_prefix and the map as world frame."""
    return ros_messages(result, list(SPEC.arm_joints), base_frame(SPEC),
                        RosOptions(joint_prefix=PREFIX, world_frame_id="map"), SPEC)


def _answer(result: PlanResult, ros: dict[str, Any]) -> dict[str, Any]:
    """The plan's arrays and its messages in the layout of a POST /plan answer."""
    return {"robot": SPEC.name, "times": np.asarray(result.t_s).tolist(),
            "joints": {"positions": np.asarray(result.q_rad).tolist(),
                       "velocities": np.asarray(result.qdot_rad_s).tolist(),
                       "accelerations": np.asarray(result.qddot_rad_s2).tolist()},
            "base": {"poses": np.asarray(result.base_pose_world).tolist(),
                     "velocities": np.asarray(result.base_cmd).tolist()},
            "ros": ros}


# ------------------------------------------------------------------- the arm's trajectory


def test_the_controllers_interpolation_of_the_points_is_the_plans_own_motion(result, ros):
    motion = motion_from_answer(_answer(result, ros))
    t_s = dense_times(motion.t_s[0], motion.t_s[-1])           # the JTC's 1 kHz updates
    q_own, qd_own, _ = plan_own_sample(motion, t_s)
    q_jtc, qd_jtc, _ = controller_sample(motion, t_s)           # as the points say: cubic
    assert motion.ros_qdd_rad_s2 is None, "points with accelerations make the JTC fit quintics"
    assert np.abs(q_jtc - q_own).max() <= 1e-9
    assert np.abs(qd_jtc - qd_own).max() <= 1e-9
    # what the accelerations would cost: the quintic through the held ones leaves the plan
    q_quintic, _, _ = controller_sample(motion, t_s, rule="quintic")
    assert np.abs(q_quintic - q_own).max() > 1e-6


def test_points_are_the_plans_samples_with_positions_and_velocities(result, ros):
    points = ros["joint_trajectory"]["points"]
    t = np.asarray(result.t_s)
    assert len(points) == t.size
    for k in (0, 37, t.size - 1):
        assert points[k]["positions"] == np.asarray(result.q_rad)[k].tolist()
        assert points[k]["velocities"] == np.asarray(result.qdot_rad_s)[k].tolist()
        assert points[k]["accelerations"] == [] and points[k]["effort"] == []
        assert _secs(points[k]["time_from_start"]) == pytest.approx(t[k] - t[0], abs=1e-9)


# ----------------------------------------------------------------------- names and frames


def test_the_joint_prefix_is_on_every_joint_name(ros):
    want = [PREFIX + n for n in SPEC.arm_joints]
    goal = ros["follow_joint_trajectory_goal"]
    assert ros["joint_trajectory"]["joint_names"] == want
    assert goal["trajectory"]["joint_names"] == want
    assert [t["name"] for t in goal["path_tolerance"]] == want
    assert [t["name"] for t in goal["goal_tolerance"]] == want


def test_without_options_the_names_are_the_urdfs_and_the_world_is_odom(result):
    ros = ros_messages(result, list(SPEC.arm_joints), base_frame(SPEC))
    assert ros["joint_trajectory"]["joint_names"] == list(SPEC.arm_joints)
    assert ros["world_frame_id"] == ros["frames"]["world"] == "odom"
    assert ros["base_path"]["header"]["frame_id"] == "odom"
    assert ros["frames"]["arm_base"] == "base" and ros["frames"]["arm_mount"] is None


def test_frames_are_named_as_ur_description_and_mir_description_name_them(ros):
    frames = ros["frames"]
    assert (frames["base"], frames["base_link"]) == ("base_footprint", "base_link")
    assert (frames["arm_base_link"], frames["arm_base"], frames["tool"]) == \
        ("ur_base_link", "ur_base", "ur_tool0")
    # our URDF's arm base_link is the DH base: ur_description's base
    assert frames["urdf"] == {"base_footprint": "base_footprint", "base_link": "ur_base",
                              "tool0": "ur_tool0"}
    assert set(frames["urdf"]) <= set(SPEC.frames)
    assert ros["base_frame_id"] == "base_footprint" and ros["world_frame_id"] == "map"


def test_the_arm_mount_puts_ur_base_where_our_urdf_puts_its_arm_base_link(ros):
    mount = ros["frames"]["arm_mount"]
    assert (mount["parent"], mount["child"]) == ("base_footprint", "ur_base_link")
    assert mount["xyz_m"] == pytest.approx(SPEC.mount_xyz_m, abs=1e-12)
    # ur_description: base = base_link turned by pi about z
    ur_base = Rotation.from_euler("xyz", mount["rpy_rad"]) * Rotation.from_euler("z", math.pi)
    ours = Rotation.from_euler("xyz", SPEC.mount_rpy_rad)
    assert np.abs(ur_base.as_matrix() - ours.as_matrix()).max() <= 1e-12


def test_every_pose_and_path_is_in_the_world_frame_at_its_time(result, ros):
    t = np.asarray(result.t_s)
    base = np.asarray(result.base_pose_world)
    ee = np.asarray(result.ee_position_world_m)
    for name in ("base_path", "tool_path"):
        path = ros[name]
        assert path["header"]["frame_id"] == "map" and len(path["poses"]) == t.size
        for k, pose in enumerate(path["poses"]):
            assert pose["header"]["frame_id"] == "map"
            assert _secs(pose["header"]["stamp"]) == pytest.approx(t[k] - t[0], abs=1e-9)
    for k in (0, 50, t.size - 1):
        p = ros["base_path"]["poses"][k]["pose"]
        assert [p["position"]["x"], p["position"]["y"], p["position"]["z"]] == \
            pytest.approx([base[k, 0], base[k, 1], 0.0], abs=1e-12)
        q = p["orientation"]
        yaw = math.atan2(2 * q["w"] * q["z"], 1 - 2 * q["z"] ** 2)
        assert math.remainder(yaw - base[k, 2], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
        tool = ros["tool_path"]["poses"][k]["pose"]["position"]
        assert [tool["x"], tool["y"], tool["z"]] == pytest.approx(ee[k], abs=1e-12)


def test_header_stamps_are_builtin_interfaces_time_in_the_schema():
    defs = RosPlan.model_json_schema()["$defs"]
    assert defs["Header"]["properties"]["stamp"]["$ref"] == "#/$defs/Time"
    assert defs["JointTrajectoryPoint"]["properties"]["time_from_start"]["$ref"] == \
        "#/$defs/Duration"
    assert set(defs["Time"]["properties"]) == {"sec", "nanosec"}
    assert ros_time(2.5) == {"sec": 2, "nanosec": 500_000_000}


# ------------------------------------------------------------------ the goal and the base


def test_the_goal_is_the_trajectory_with_the_ur_drivers_tolerances(ros):
    goal = ros["follow_joint_trajectory_goal"]
    assert goal["trajectory"] == ros["joint_trajectory"]
    assert {t["position"] for t in goal["path_tolerance"]} == {0.2}
    assert {t["position"] for t in goal["goal_tolerance"]} == {0.1}
    assert all(t["velocity"] == t["acceleration"] == 0.0
               for t in goal["path_tolerance"] + goal["goal_tolerance"])
    assert _secs(goal["goal_time_tolerance"]) == pytest.approx(0.6)
    assert ros["arm_action"] == {
        "ros1": "/scaled_pos_joint_traj_controller/follow_joint_trajectory",
        "ros2": "/scaled_joint_trajectory_controller/follow_joint_trajectory"}


def test_stamped_commands_are_the_twists_at_their_times_in_the_base_frame(ros):
    plain, stamped = ros["base_commands"], ros["base_commands_stamped"]
    assert len(plain) == len(stamped) > 1
    for tw, ts in zip(plain, stamped, strict=True):
        assert ts["twist"] == tw["twist"]
        assert ts["header"]["stamp"] == tw["time_from_start"]
        assert ts["header"]["frame_id"] == "base_footprint"
        assert (tw["twist"]["linear"]["y"], tw["twist"]["angular"]["x"]) == (0.0, 0.0)


def test_base_commands_are_the_plans_stream_on_the_50_hz_grid(result, ros):
    cmd = np.asarray(result.base_cmd)
    t = np.asarray(result.t_s)
    plain = ros["base_commands"]
    t_cmd = np.array([_secs(c["time_from_start"]) for c in plain])
    sent = np.array([[c["twist"]["linear"]["x"], c["twist"]["angular"]["z"]] for c in plain])
    assert ros["base_command_rate_hz"] == 50.0
    assert ros["base_command_ramp"] == {"v_accel_m_s2": SPEC.limits.v_accel_max_m_s2,
                                        "omega_accel_rad_s2": SPEC.limits.omega_accel_max_rad_s2}
    ticks = t_cmd * ros["base_command_rate_hz"]
    assert t_cmd[0] == 0.0 and np.abs(ticks - np.round(ticks)).max() < 1e-6
    assert np.all(np.diff(t_cmd) > 0)
    assert sent[0] == pytest.approx(cmd[0], abs=1e-12)  # the plan starts on its first command
    assert sent[-1] == pytest.approx(cmd[-1], abs=1e-9)  # and ends on the one after it
    assert t_cmd[-1] <= t[-1] - t[0] + 0.1
    # within the ramp limits per tick; the plan's own steps would ask for more
    per_tick = np.abs(np.diff(sent, axis=0)).max(axis=0) * ros["base_command_rate_hz"]
    assert per_tick[0] <= SPEC.limits.v_accel_max_m_s2 * (1 + 1e-9)
    assert per_tick[1] <= SPEC.limits.omega_accel_max_rad_s2 * (1 + 1e-9)


def test_a_ramped_base_driven_by_the_stream_stays_on_the_planned_arcs(result, ros):
    from evaluation.controller import EXACT_BASE, MIR_RAMPED_BASE, replay_base

    motion = motion_from_answer(_answer(result, ros))
    t_s = dense_times(motion.t_s[0], motion.t_s[-1])
    arcs = replay_base(motion, t_s, EXACT_BASE).pose_world
    lag_m = {src: np.linalg.norm(replay_base(motion, t_s, MIR_RAMPED_BASE, source=src)
                                 .pose_world[:, :2] - arcs[:, :2], axis=1).max()
             for src in ("plan", "stream")}
    assert lag_m["stream"] < 0.2e-3   # measured 0.07 mm on the ellipse
    assert lag_m["plan"] > 1e-3       # its own commands: 2.4 mm


def _braking_ticks(send_s: np.ndarray, stamp_s: np.ndarray, end_s: float, timeout_s: float
                   ) -> int:
    """Ticks (100 Hz, until end_s) at which diff_drive_controller would brake: the newest
    message received is older (by its stamp) than the timeout."""
    ticks = np.arange(0.0, end_s, 0.01)
    newest = np.searchsorted(send_s, ticks, side="right") - 1
    return int(np.sum(ticks - stamp_s[newest] > timeout_s))


def test_republishing_at_the_command_rate_keeps_the_timeout_from_firing(result, ros):
    t_cmd = np.array([_secs(c["header"]["stamp"]) for c in ros["base_commands_stamped"]])
    rate_hz, timeout_s = ros["base_command_rate_hz"], ros["base_command_timeout_s"]
    assert timeout_s == 0.5 and rate_hz * timeout_s >= 2   # a lost message is no stop
    coarse = t_cmd[::5]                                     # 1 s apart: held longer than 0.5 s
    # each command sent once, with its own stamp: the controller brakes between them
    assert _braking_ticks(coarse, coarse, t_cmd[-1], timeout_s) > 0
    # the command in force re-sent at the rate, stamped when sent: never
    resend_s = np.arange(0.0, t_cmd[-1], 1.0 / rate_hz)
    assert _braking_ticks(resend_s, resend_s, t_cmd[-1], timeout_s) == 0


def test_the_messages_validate_against_the_response_model(result, ros):
    RosPlan.model_validate(ros)
    assert "follow_joint_trajectory_goal" in PlanResponse.model_json_schema()["$defs"]["RosPlan"][
        "required"]


# ------------------------------------------------------------------------- the request


def test_the_ros_request_field_gives_the_prefix_and_world_frame():
    req = PlanRequest.model_validate({**example("ellipse"),
                                      "ros": {"joint_prefix": "ur_", "world_frame_id": "map"}})
    assert ros_options(req) == RosOptions("ur_", "map")
    assert ros_options(PlanRequest.model_validate(example("ellipse"))) == RosOptions("", "odom")


@pytest.mark.parametrize("ros", [{"joint_prefix": "ur prefix"}, {"joint_prefix": "/ur_"},
                                 {"world_frame_id": ""}, {"world_frame_id": 3},
                                 {"frame": "map"}])
def test_a_bad_ros_field_is_rejected(ros):
    with pytest.raises(ValidationError):
        PlanRequest.model_validate({**example("ellipse"), "ros": ros})


# ------------------------------------------------------------------------- over HTTP


@pytest.fixture(scope="module")
def client():
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from app.workers import WorkerPool

    settings = Settings(workers=1, queue_size=1, max_samples=500)
    with WorkerPool(settings.workers, settings.queue_size) as pool, \
            TestClient(create_app(settings, pool=pool)) as c:
        yield c


def test_the_requests_ros_field_names_the_answers_joints_and_frames(client):
    from solver.trajectories import line

    t, p, o = line((0.6, 0.4, 1.2), (0.9, 0.5, 1.3), 4.0, 21)
    req = {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                          "orientations": o.tolist()},
           "ros": {"joint_prefix": "ur_", "world_frame_id": "map"}}
    r = client.post("/plan", json=req)
    assert r.status_code == 200, r.text
    body = r.json()
    ros = body["ros"]
    assert ros["joint_trajectory"]["joint_names"] == ["ur_" + n for n in body["joint_names"]]
    assert ros["world_frame_id"] == "map" and ros["tool_path"]["header"]["frame_id"] == "map"
    assert ros["frames"]["arm_mount"]["child"] == "ur_base_link"
    PlanResponse.model_validate(body)


def test_request_weights_reach_the_problem_including_jerk() -> None:
    req = PlanRequest.model_validate({**example("ellipse"),
                                      "weights": {"jerk": 0.05, "singularity": 0.2}})
    problem = request_to_problem(req, max_samples=20000, max_solve_time_s=120)
    assert problem.weights.jerk == 0.05 and problem.weights.singularity == 0.2
    assert problem.weights.smoothness == 1.0  # the others keep their defaults


def test_a_plan_gentler_than_the_driver_gets_a_stream_shaped_for_the_drivers_ramps():
    # Planned with 0.3 m/s^2 / 0.4 rad/s^2 for a MiR whose driver ramps at 2.0 / 2.5: the
    # stream shaped for the plan's limits strays on the real driver; for the driver's, it holds.
    from evaluation.controller import MIR_RAMPED_BASE, replay_base

    req = PlanRequest.model_validate({**example("triangle"), "limits": {
        "v_accel_max_m_s2": 0.3, "omega_accel_max_rad_s2": 0.4}})
    problem = request_to_problem(req, max_samples=20000, max_solve_time_s=120)
    res = plan(problem)
    assert res.success, res.message
    lag_m = {}
    for name, options, ramp in (
            ("plan", RosOptions(), (0.3, 0.4)),
            ("driver", RosOptions(driver_v_accel_m_s2=2.0, driver_omega_accel_rad_s2=2.5),
             (2.0, 2.5))):
        msgs = ros_messages(res, list(SPEC.arm_joints), base_frame(SPEC), options, SPEC,
                            problem.limits)
        assert tuple(msgs["base_command_ramp"].values()) == ramp
        motion = motion_from_answer(_answer(res, msgs))
        driven = replay_base(motion, motion.t_s, MIR_RAMPED_BASE, source="stream")
        lag_m[name] = float(np.linalg.norm(
            driven.pose_world[:, :2] - motion.base_pose_world[:, :2], axis=1).max())
    print(f"stream on the MiR's driver: shaped for the plan {lag_m['plan'] * 1e3:.2f} mm, "
          f"for the driver {lag_m['driver'] * 1e3:.2f} mm")
    assert lag_m["driver"] < 0.5 * lag_m["plan"]
