"""Translation only: a :class:`PlanRequest` to the core's :class:`PlanningProblem`, and a
:class:`PlanResult` to the JSON answer (including its ROS 2 message layouts). No planning here.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import gc
import math
import pickle
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import orjson

from app.errors import error_body, invalid_field
from app.errors import field_loc as field_loc  # re-exported: app/cli.py imports it from here
from app.schemas import BoxIn, CylinderIn, PlanRequest
from robots.model import load_robot
from robots.spec import Limits, RobotSpec, get_robot
from solver.base_commands import BASE_COMMAND_RATE_HZ, BaseCommandStream, command_stream
from solver.problem import (
    Boundary,
    Collision,
    Environment,
    FixedStart,
    Obstacle,
    ObstacleShape,
    OrientationMode,
    PlanningProblem,
    ProblemError,
    Tracking,
    TrackingMode,
    Weights,
)
from solver.result import PlanResult
from solver.schedule import Schedule, scheduled

_NS = 1_000_000_000
MAX_DURATION_S = 1e6  # ~11.6 days: longer is no motion plan, and its sums lose precision


DEFAULT_RUN_OUT_S = 2.0  # a cyclic path asked to end at rest stops over this long


def _collision(req: PlanRequest) -> dict[str, Any]:
    """The problem's environment and collision settings from the request (core defaults)."""
    out: dict[str, Any] = {}
    if req.environment is not None:
        obstacles = tuple(
            Obstacle(ObstacleShape(o.shape), tuple(o.center),  # type: ignore[arg-type]
                     size_m=tuple(o.size) if isinstance(o, BoxIn) else None,  # type: ignore[arg-type]
                     yaw_rad=o.yaw if isinstance(o, BoxIn) else 0.0,
                     radius_m=None if isinstance(o, BoxIn) else o.radius,
                     height_m=o.height if isinstance(o, CylinderIn) else None)
            for o in req.environment.obstacles)
        out["environment"] = Environment(floor=req.environment.floor, obstacles=obstacles)
    if req.collision is not None:
        c = req.collision
        given = {"clearance_m": c.clearance_m, "tool_clearance_m": c.tool_clearance_m,
                 "self_clearance_m": c.self_clearance_m}
        out["collision"] = Collision(enabled=c.enabled, self_collision=c.self,
                                     **{k: v for k, v in given.items() if v is not None})
    return out


def request_to_problem(req: PlanRequest, *, max_samples: int, max_solve_time_s: float
                       ) -> PlanningProblem:
    """The core's problem for ``req``. Raises ProblemError (422) or UnknownRobotError (404)."""
    spec = get_robot(req.robot)
    traj = req.trajectory
    n = len(traj.times)
    if n > max_samples:
        raise ProblemError("trajectory.times",
                           f"too many samples: {n} > {max_samples} (the server's max_samples)")
    span = traj.times[-1] - traj.times[0]
    if span > MAX_DURATION_S:
        raise ProblemError("trajectory.times",
                           f"spans {span:.6g} s; at most {MAX_DURATION_S:g} s can be planned")
    for name, rows in (("positions", traj.positions), ("orientations", traj.orientations)):
        if rows is not None and len(rows) != n:
            raise ProblemError(f"trajectory.{name}",
                               f"needs one row per time stamp: {len(rows)} rows for {n} times")

    weights = Weights()
    if req.weights is not None:
        weights = Weights(**{**weights.__dict__, **req.weights.model_dump(exclude_none=True)})
    tracking = Tracking()
    if req.tracking is not None:
        given = req.tracking.model_dump(exclude_none=True)
        if "mode" in given:
            given["mode"] = TrackingMode(given["mode"])
        tracking = Tracking(**{**tracking.__dict__, **given})
    limits = None
    if req.limits is not None:
        overrides = req.limits.model_dump(exclude_none=True)
        for key, value in overrides.items():
            if isinstance(value, list) and len(value) != spec.n_joints:
                raise ProblemError(f"limits.{key}",
                                   f"needs {spec.n_joints} values (one per joint) or one "
                                   f"number, got {len(value)}")
        limits = spec.limits.override(**overrides)
    start = None
    if req.start is not None and (req.start.base is not None or req.start.joints is not None):
        start = FixedStart(
            base_pose_world=tuple(req.start.base) if req.start.base is not None else None,
            q_rad=tuple(req.start.joints) if req.start.joints is not None else None)
    extra: dict[str, Any] = _collision(req)
    budget = max_solve_time_s if req.max_solve_time_s is None else min(req.max_solve_time_s,
                                                                        max_solve_time_s)
    if req.max_iterations is not None:
        extra["max_iterations"] = req.max_iterations
    problem = PlanningProblem(
        t_s=np.asarray(traj.times, dtype=float),
        positions_world_m=np.asarray(traj.positions, dtype=float),
        orientations_xyzw=(None if traj.orientations is None
                           else np.asarray(traj.orientations, dtype=float)),
        robot=load_robot(spec.name),
        orientation=None if req.orientation is None else OrientationMode(req.orientation),
        cyclic=req.cyclic,
        boundary=Boundary(req.boundary),
        start=start,
        weights=weights,
        tracking=tracking,
        limits=limits,
        max_solve_time_s=float(budget),
        **extra,
    )
    schedule = _schedule(req)
    schedule.check(problem)
    n_run = schedule.n_samples(problem)
    if n_run > max_samples:  # counted before any is built (600 s of run-up on 0.1 ms steps)
        field = "laps" if schedule.laps > 1 else (
            "approach_s" if schedule.approach_s >= schedule.run_out_s else "run_out_s")
        raise ProblemError(field, f"the laps, run-up and run-out make {n_run} samples "
                           f"> {max_samples} (the server's max_samples)")
    return scheduled(problem, schedule)


def _schedule(req: PlanRequest) -> Schedule:
    """Laps, run-up and run-out of the request; a cyclic path asked to end at rest, or given a
    run-up, gets a run-out of ``DEFAULT_RUN_OUT_S`` unless it names one."""
    run_out = req.run_out_s
    if run_out is None:
        # A run-up makes a closed path's plan an open one, which ends at rest in any case:
        # without a run-out, hard at its last sample (the seed ellipse with a 3 s run-up: 76
        # iterations, with the run-out 30).
        ends_at_rest = req.end_at_rest or bool(req.approach_s)
        run_out = DEFAULT_RUN_OUT_S if (req.cyclic and ends_at_rest) else 0.0
    if req.end_at_rest and not req.cyclic and req.boundary == "free":
        raise ProblemError("end_at_rest", "an open path with boundary 'free' ends moving: "
                           "ask for boundary 'rest' to end at rest")
    if run_out == 0.0 and req.cyclic and req.end_at_rest:  # run_out_s given as 0
        # Not silently dropped: a closed path comes to rest only on a run-out.
        raise ProblemError("run_out_s", "end_at_rest on a cyclic path needs a run-out: give "
                           "run_out_s > 0 (or leave it out for the default) or end_at_rest false")
    return Schedule(laps=req.laps, approach_s=req.approach_s or 0.0, run_out_s=run_out)


def duration(seconds: float) -> dict[str, int]:
    """builtin_interfaces/Duration of a non-negative time in seconds."""
    total_ns = int(round(max(0.0, float(seconds)) * _NS))
    return {"sec": total_ns // _NS, "nanosec": total_ns % _NS}


def durations(seconds: np.ndarray) -> list[dict[str, int]]:
    """:func:`duration` of each time (s) in ``seconds``, rounded the same way (half to even)
    but in one numpy pass: a long plan has one per sample and per path pose."""
    total_ns = np.round(np.maximum(np.asarray(seconds, dtype=float), 0.0) * _NS).astype(np.int64)
    sec, nanosec = np.divmod(total_ns, _NS)
    return [{"sec": s, "nanosec": n} for s, n in zip(sec.tolist(), nanosec.tolist(), strict=True)]


def _rows(a: np.ndarray | None) -> np.ndarray | list[Any]:
    """A float array as the JSON encoder takes it directly (C-contiguous; :func:`dumps`)."""
    if a is None:
        return []
    return np.ascontiguousarray(a, dtype=float)


def _finite_or_none(x: Any) -> Any:
    """JSON has no NaN or Inf: map them to null, recursively."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (np.floating, np.integer)):
        return _finite_or_none(x.item())
    if isinstance(x, np.ndarray):
        return _finite_or_none(x.tolist())
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def solver_info(result: PlanResult) -> dict[str, Any]:
    return {"iterations": int(result.iterations), "ipopt_status": str(result.ipopt_status),
            "build_time_s": float(result.build_time_s),
            "solve_time_s": float(result.solve_time_s),
            "guess_time_s": float(result.guess_time_s),
            "objective": None if result.objective is None else float(result.objective),
            "attempts": [a.as_dict() for a in result.attempts]}


def _status_value(status: Any) -> str:
    return str(getattr(status, "value", status))


_URDF_ROOT = re.compile(r"<link\s+name=\"([^\"]+)\"")

# The UR drivers' trajectory actions (ROS 1 ur_robot_driver, ROS 2 Universal_Robots_ROS2_Driver).
ROS1_ARM_ACTION = "/scaled_pos_joint_traj_controller/follow_joint_trajectory"
ROS2_ARM_ACTION = "/scaled_joint_trajectory_controller/follow_joint_trajectory"
# The UR driver's own trajectory constraints (ROS 1 config/ur5e_controllers.yaml: trajectory
# 0.2 rad, goal 0.1 rad, goal_time 0.6 s; ROS 2 ur_controllers.yaml has the same joint values
# and goal_time 0, i.e. no bound), sent in the goal so that they hold whatever the driver loads.
UR_PATH_TOLERANCE_RAD = 0.2
UR_GOAL_TOLERANCE_RAD = 0.1
UR_GOAL_TIME_TOLERANCE_S = 0.6
# diff_drive_controller brakes when the newest command is older than cmd_vel_timeout (0.5 s by
# default, ROS 1 and ROS 2): the command in force is re-published at BASE_COMMAND_RATE_HZ (the
# stream's tick rate, solver.base_commands), 25 per timeout.
BASE_COMMAND_TIMEOUT_S = 0.5
# ur_description's base_link is REP-103 aligned (x forward); its 'base' (the UR controller's
# Base, DH frame 0, our URDF's arm base_link) is base_link turned by pi about z.
_UR_BASE_FROM_BASE_LINK_YAW_RAD = math.pi


@dataclass(frozen=True)
class RosOptions:
    """How the answer names things for the robot's ROS drivers (the request's ``ros``).

    ``joint_prefix``: the UR driver's ``tf_prefix``, put before every arm joint and arm frame
    name; ``world_frame_id``: the fixed frame of every pose and path (``odom`` or ``map``);
    ``driver_v_accel_m_s2`` / ``driver_omega_accel_rad_s2``: the base driver's own ramps, which
    the command stream is shaped for (None: the plan's limits).
    """

    joint_prefix: str = ""
    world_frame_id: str = "odom"
    driver_v_accel_m_s2: float | None = None
    driver_omega_accel_rad_s2: float | None = None


def ros_options(req: PlanRequest) -> RosOptions:
    """The request's ROS naming options (defaults when it has none)."""
    if req.ros is None:
        return RosOptions()
    return RosOptions(joint_prefix=req.ros.joint_prefix, world_frame_id=req.ros.world_frame_id,
                      driver_v_accel_m_s2=req.ros.driver_v_accel_m_s2,
                      driver_omega_accel_rad_s2=req.ros.driver_omega_accel_rad_s2)


def base_frame(spec: RobotSpec) -> str:
    """The URDF's first link: the base frame on the floor (base_footprint for the MiR100, as
    mir_description names it; its base_link coincides with it)."""
    return _urdf_root_link(str(spec.urdf_path))


@functools.lru_cache(maxsize=16)
def _urdf_root_link(urdf_path: str) -> str:
    # Read once per process: every plan answer names it, and a worker's robots do not change.
    try:
        with open(urdf_path, encoding="utf-8") as f:
            match = _URDF_ROOT.search(f.read())
    except OSError:
        match = None
    return match.group(1) if match else "base_footprint"


def ros_frames(options: RosOptions, base_frame_id: str, spec: RobotSpec | None = None
               ) -> dict[str, Any]:
    """The frames of the answer as the drivers name them, and our URDF's frames mapped to them.

    The MiR's frames (mir_description: ``base_footprint``, and ``base_link`` at the same pose)
    carry no prefix; the arm's (ur_description: ``base_link``, ``base``, ``tool0``) carry
    ``joint_prefix``. Our URDF's arm ``base_link`` is the DH base frame, i.e. ur_description's
    ``base``; without a prefix ur_description's ``base_link`` clashes with the MiR's, so a
    robot with both descriptions in one TF tree uses a prefix (e.g. ``ur_``).
    """
    p = options.joint_prefix
    frames: dict[str, Any] = {
        "world": options.world_frame_id, "base": base_frame_id, "base_link": "base_link",
        "arm_base_link": p + "base_link", "arm_base": p + "base", "tool": p + "tool0",
        "urdf": {base_frame_id: base_frame_id, "base_link": p + "base", "tool0": p + "tool0"},
        "arm_mount": None}
    if spec is not None:
        frames["arm_mount"] = _arm_mount(spec, base_frame_id, p + "base_link")
    return frames


def _arm_mount(spec: RobotSpec, parent: str, child: str) -> dict[str, Any]:
    """ur_description's ``base_link`` in the base frame (m, rad; URDF rpy): our mount joint
    places the DH base (ur_description's ``base``), which is base_link turned by pi about z."""
    return {"parent": parent, "child": child, "xyz_m": [float(v) for v in spec.mount_xyz_m],
            "rpy_rad": list(_arm_mount_rpy_rad(tuple(spec.mount_rpy_rad)))}


@functools.lru_cache(maxsize=16)
def _arm_mount_rpy_rad(mount_rpy_rad: tuple[float, ...]) -> tuple[float, ...]:
    # Once per mount: scipy's rotations cost ~0.1 ms, on every answer otherwise.
    from scipy.spatial.transform import Rotation

    ur_base_in_base = Rotation.from_euler("xyz", mount_rpy_rad)
    base_link = ur_base_in_base * Rotation.from_euler("z", -_UR_BASE_FROM_BASE_LINK_YAW_RAD)
    return tuple(0.0 if abs(a) < 1e-12 else float(a) for a in base_link.as_euler("xyz"))


def ros_time(seconds: float) -> dict[str, int]:
    """builtin_interfaces/Time of an instant ``seconds`` after the plan's start (>= 0)."""
    return duration(seconds)


def _joint_tolerances(names: list[str], position_rad: float) -> list[dict[str, Any]]:
    """control_msgs/JointTolerance per joint; 0 velocity and acceleration: the driver's own."""
    return [{"name": n, "position": position_rad, "velocity": 0.0, "acceleration": 0.0}
            for n in names]


def _joint_trajectory(result: PlanResult, names: list[str], t_rel_s: np.ndarray
                      ) -> dict[str, Any]:
    """trajectory_msgs/JointTrajectory: positions and velocities, accelerations left empty.

    The plan holds each joint acceleration from t_k to t_k+1, so its motion is a quadratic per
    interval; the controllers (ros2_control's JointTrajectoryController, ROS 1's too) fit the
    cubic through positions and velocities, which is that quadratic exactly (9e-16 rad from
    the plan at 1 kHz on the seed's ellipse). With the accelerations they would fit the quintic
    through them, whose end acceleration is the next interval's: every segment bends off the
    plan (7.3e-6 rad on the ellipse, more where the acceleration jumps further).
    """
    q, qd = (np.asarray(a, dtype=float).tolist() for a in (result.q_rad, result.qdot_rad_s))
    points = [{"positions": qk, "velocities": qdk, "accelerations": [], "effort": [],
               "time_from_start": stamp}
              for qk, qdk, stamp in zip(q, qd, durations(t_rel_s), strict=True)]
    # stamp 0: the controller starts the trajectory when it receives it
    return {"header": {"stamp": ros_time(0.0), "frame_id": ""}, "joint_names": names,
            "points": points}


def _twist(v_m_s: float, omega_rad_s: float) -> dict[str, Any]:
    """geometry_msgs/Twist of a unicycle command in the base frame."""
    return {"linear": {"x": float(v_m_s), "y": 0.0, "z": 0.0},
            "angular": {"x": 0.0, "y": 0.0, "z": float(omega_rad_s)}}


def _pose_path(t_rel_s: np.ndarray, xyz: np.ndarray, quat_xyzw: np.ndarray, frame_id: str
               ) -> dict[str, Any]:
    """nav_msgs/Path: each pose stamped with its time from the plan start, all in frame_id."""
    poses = [{"header": {"stamp": stamp, "frame_id": frame_id},
              "pose": {"position": {"x": p[0], "y": p[1], "z": p[2]},
                       "orientation": {"x": o[0], "y": o[1], "z": o[2], "w": o[3]}}}
             for stamp, p, o in zip(durations(t_rel_s), np.asarray(xyz, dtype=float).tolist(),
                                    np.asarray(quat_xyzw, dtype=float).tolist(), strict=True)]
    return {"header": {"stamp": ros_time(0.0), "frame_id": frame_id}, "poses": poses}


def _paths(result: PlanResult, t_rel_s: np.ndarray, world: str) -> dict[str, Any]:
    """The planned base poses (on the floor) and the achieved tool poses as paths in world."""
    base = np.asarray(result.base_pose_world, dtype=float)
    half_yaw = 0.5 * base[:, 2]
    base_quat = np.column_stack([np.zeros_like(half_yaw), np.zeros_like(half_yaw),
                                 np.sin(half_yaw), np.cos(half_yaw)])
    base_xyz = np.column_stack([base[:, :2], np.zeros(len(base))])
    return {"base_path": _pose_path(t_rel_s, base_xyz, base_quat, world),
            "tool_path": _pose_path(t_rel_s, np.asarray(result.ee_position_world_m, dtype=float),
                                    np.asarray(result.ee_orientation_xyzw, dtype=float), world)}


def base_command_stream(result: PlanResult, spec: RobotSpec | None = None,
                        limits: Limits | None = None, options: RosOptions | None = None
                        ) -> BaseCommandStream:
    """The plan's base commands as the stream a driver ramping at its acceleration limits
    follows (the ``options``' driver limits, else ``limits``, else the robot's, else the
    defaults; solver/base_commands.py), at BASE_COMMAND_RATE_HZ."""
    lim = limits or (spec.limits if spec is not None else None)
    v_accel, omega_accel = ((lim.v_accel_max_m_s2, lim.omega_accel_max_rad_s2) if lim is not None
                            else (Limits.v_accel_max_m_s2, Limits.omega_accel_max_rad_s2))
    if options is not None:
        v_accel = options.driver_v_accel_m_s2 or v_accel
        omega_accel = options.driver_omega_accel_rad_s2 or omega_accel
    return command_stream(np.asarray(result.t_s, dtype=float),
                          np.asarray(result.base_cmd, dtype=float), v_accel, omega_accel,
                          BASE_COMMAND_RATE_HZ)


def _base_commands(stream: BaseCommandStream, t0_s: float, frame_id: str) -> dict[str, Any]:
    """The stream as timed Twists and TwistStamped, and the limits it was shaped for."""
    stamps = durations(stream.t_s - t0_s)
    twists = [_twist(v, w) for v, w in zip(stream.v_m_s.tolist(), stream.omega_rad_s.tolist(),
                                            strict=True)]
    return {
        "base_commands": [{"time_from_start": stamp, "twist": twist}
                          for stamp, twist in zip(stamps, twists, strict=True)],
        "base_commands_stamped": [{"header": {"stamp": stamp, "frame_id": frame_id},
                                   "twist": twist}
                                  for stamp, twist in zip(stamps, twists, strict=True)],
        "base_command_rate_hz": stream.rate_hz,
        "base_command_ramp": {"v_accel_m_s2": stream.v_accel_m_s2,
                              "omega_accel_rad_s2": stream.omega_accel_rad_s2},
    }


def ros_messages(result: PlanResult, joint_names: list[str], frame_id: str,
                 options: RosOptions | None = None, spec: RobotSpec | None = None,
                 limits: Limits | None = None) -> dict[str, Any]:
    """The plan as the ROS messages its drivers take (JSON layouts of the ROS 2 messages).

    ``frame_id`` is the base frame (cmd_vel's), ``options`` the request's naming, ``spec`` the
    robot (for the arm's mount), ``limits`` the plan's (the base ramps unless ``options``
    name the driver's own; default the robot's).
    Every time is measured from the plan's first point (the request's first time stamp, or a
    run-up's first sample before it): ``time_from_start``
    (Duration) and the stamps (Time) of the stamped commands and the paths; a publisher adds
    its start instant T0. The base commands (Twist and TwistStamped) are the plan's commands
    as a stream on the 50 Hz grid from T0 (:func:`base_command_stream`): an entry where the
    command changes, each held until the next. A driver that ramps at ``base_command_ramp``
    and ticks on that grid covers the plan's base path (the steps of the plan's own commands,
    reached by such ramps, would lag by dv^2 / (2 a) each, adding up). The command in force is
    to be re-published every 1 / ``base_command_rate_hz`` s (a TwistStamped stamped with the
    instant it is sent), which keeps diff_drive_controller's ``cmd_vel_timeout`` from firing.
    """
    options = options or RosOptions()
    names = [options.joint_prefix + n for n in joint_names]
    t = np.asarray(result.t_s, dtype=float)
    t_rel = t - t[0]
    trajectory = _joint_trajectory(result, names, t_rel)
    stream = base_command_stream(result, spec, limits, options)
    return {
        "joint_trajectory": trajectory,
        "follow_joint_trajectory_goal": {
            "trajectory": trajectory,  # the same message
            "path_tolerance": _joint_tolerances(names, UR_PATH_TOLERANCE_RAD),
            "goal_tolerance": _joint_tolerances(names, UR_GOAL_TOLERANCE_RAD),
            "goal_time_tolerance": duration(UR_GOAL_TIME_TOLERANCE_S)},
        "arm_action": {"ros1": ROS1_ARM_ACTION, "ros2": ROS2_ARM_ACTION},
        **_base_commands(stream, float(t[0]), frame_id),
        "base_command_timeout_s": BASE_COMMAND_TIMEOUT_S,
        "base_frame_id": frame_id,
        "world_frame_id": options.world_frame_id,
        "frames": ros_frames(options, frame_id, spec),
        **_paths(result, t_rel, options.world_frame_id),
    }


def diagnostics(result: PlanResult) -> list[dict[str, Any]]:
    return [_finite_or_none(d.as_dict()) for d in result.diagnostics]


@dataclass
class PlanOutcome:
    """What a worker sends back: the HTTP status, the JSON body, and fields for the log line;
    with a plan, its warm-start data (pickled, opaque to the HTTP process)."""

    http_status: int
    body: bytes
    status: str
    iterations: int
    build_time_s: float
    solve_time_s: float
    warm_start: bytes | None = None
    warm_started: bool = False


def result_to_body(result: PlanResult, problem: PlanningProblem,
                   ros: RosOptions | None = None, *, plain: bool = True
                   ) -> tuple[int, dict[str, Any]]:
    """(HTTP status, JSON-ready dict) for a core result: 200 with the plan, or 422 saying why;
    ``ros`` names the ROS messages' joints and frames (the request's ``ros``). The dict holds
    plain lists and ``None`` for NaN, as the answer's JSON parses; with ``plain=False`` the
    plan's rows stay numpy arrays (NaN included), for :func:`dumps` (the service's path)."""
    with _collector_paused():
        code, body = _answer(result, problem, ros)
        return (code, orjson.loads(dumps(body))) if plain else (code, body)


@contextlib.contextmanager
def _collector_paused() -> Any:
    """Python's cyclic garbage collector paused while an answer is built and written: a long
    plan's answer is ~10^5 small dicts and lists, none in a cycle (reference counting frees
    them), and at 12000 samples the collector's passes over them took 3/4 of building it."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _answer(result: PlanResult, problem: PlanningProblem, ros: RosOptions | None
            ) -> tuple[int, dict[str, Any]]:
    """:func:`result_to_body` with ``plain=False``."""
    status = _status_value(result.status)
    if not result.success or not result.has_trajectory:
        return 422, error_body(status, result.message or f"no plan: {status}",
                               diagnostics=diagnostics(result), solver=solver_info(result))
    spec = problem.robot.spec
    names = list(result.joint_names) or list(spec.arm_joints)
    metrics = result.metrics.as_dict()
    body = {
        "status": status,
        "message": result.message,
        "robot": spec.name,
        "joint_names": names,
        "times": _rows(result.t_s),
        "inserted_samples": inserted_samples(result),
        "knot_samples": inserted_samples(result, knots=True),
        "joints": {"positions": _rows(result.q_rad), "velocities": _rows(result.qdot_rad_s),
                   "accelerations": _rows(result.qddot_rad_s2)},
        "base": {"poses": _rows(result.base_pose_world), "velocities": _rows(result.base_cmd)},
        "end_effector": {"positions": _rows(result.ee_position_world_m),
                         "orientations": _rows(result.ee_orientation_xyzw)},
        "metrics": metrics,
        "diagnostics": diagnostics(result),
        "solver": solver_info(result),
        "ros": ros_messages(result, names, base_frame(spec), ros, spec, problem.limits),
    }
    return 200, body


def inserted_samples(result: PlanResult, knots: bool = False) -> list[int]:
    """Indices into the answer's times of the samples the plan inserted on the request's
    interpolant and tracks (tracking.between_samples auto), or with ``knots`` of its free
    knots (tracking.knots auto, untracked); empty when it inserted none."""
    planned = result.problem
    if planned is None or planned.inserted is None:
        return []
    marks = planned.knot_mask if knots else planned.inserted_mask & planned.tracked_mask
    return [int(k) for k in np.flatnonzero(marks)]


def plan_job(problem: PlanningProblem, warm_start: bytes | None = None,
             plan_id: str | None = None, note: str = "",
             max_warm_start_bytes: int = 0, ros: RosOptions | None = None,
             progress: Callable[..., None] | None = None) -> PlanOutcome:
    """Run the core on ``problem`` and pack the answer; runs inside a solver worker process.

    ``warm_start``: a blob of an earlier outcome to start from; ``plan_id``: the id to give this
    plan, when its blob fits in ``max_warm_start_bytes`` (the outcome then carries the blob);
    ``note``: appended to the message; ``ros``: the ROS messages' naming (default names);
    ``progress(iteration, inf_pr, seconds_left=...)``: hears of every Ipopt iteration.
    """
    # imported here: workers pay the CasADi import, not the server
    from solver.solve import plan, warm_start_fits

    ws = pickle.loads(warm_start) if warm_start is not None else None  # noqa: S301 - our own
    notes = [note] if note else []
    if ws is not None and not warm_start_fits(problem, ws):
        notes.append("warm start ignored: that plan has another shape (sample count, modes, "
                     "the jerk term on or off, or robot); planned cold")
        ws = None
    try:
        hook = None
        if progress is not None:
            def hook(k: int, violation: float, left_s: float) -> None:
                progress(k, violation, seconds_left=left_s)
        result = plan(problem, warm_start=ws, progress=hook)
    except ProblemError as exc:  # a check only the core can make (it names the field)
        invalid = invalid_field(exc.field, exc.reason)
        return PlanOutcome(http_status=invalid.http_status, body=dumps(invalid.body),
                           status=invalid.status,
                           iterations=0, build_time_s=0.0, solve_time_s=0.0)
    if notes:
        result = dataclasses.replace(
            result, message=result.message + "".join(f" [{text}]" for text in notes))
    blob = None
    if result.success and plan_id is not None and result.warm_start is not None:
        blob = pickle.dumps(result.warm_start, protocol=pickle.HIGHEST_PROTOCOL)
        if len(blob) > max_warm_start_bytes:
            blob = None
    with _collector_paused():
        code, body = result_to_body(result, problem, ros, plain=False)
        if code != 200:
            blob = None
        elif blob is not None:
            body["plan_id"] = plan_id  # only for a plan the server can keep
        encoded = dumps(body)
        del body  # freed here, by reference counting, while the collector is paused
    return PlanOutcome(http_status=code, body=encoded, status=_status_value(result.status),
                       iterations=int(result.iterations),
                       build_time_s=float(result.build_time_s),
                       solve_time_s=float(result.solve_time_s), warm_start=blob,
                       warm_started=result.warm_started)


def dumps(body: Any) -> bytes:
    """Compact JSON of an answer: numpy arrays and scalars as numbers, NaN and Inf as null
    (JSON has neither). orjson: at 12000 samples the answer is ~30 MB, which the standard
    library took seconds to write (``bench/SERVICE.md``)."""
    return orjson.dumps(body, default=_json_default, option=orjson.OPT_SERIALIZE_NUMPY)


def _json_default(obj: Any) -> Any:
    """What orjson does not take itself: arrays that are not C-contiguous, other numbers."""
    if isinstance(obj, np.ndarray):
        return np.ascontiguousarray(obj).tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON: {type(obj).__name__}")
