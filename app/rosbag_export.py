"""A plan as a ROS 2 bag (mcap or sqlite3, written with the ``rosbags`` package, no ROS needed).

Topics (ROS 2 Jazzy message types; one bag time line from ``start_ns``):

- ``/scaled_joint_trajectory_controller/joint_trajectory``: the plan's
  trajectory_msgs/JointTrajectory, once at the start, header stamp zero (the UR driver's
  controller then starts it on receipt);
- ``/cmd_vel``: geometry_msgs/Twist, the answer's base command stream (``ros.base_commands``:
  entries on the 50 Hz grid from the start, shaped for the base driver's acceleration ramps),
  each entry at its own stamp and held at the control rate in between (so a 0.5 s command
  timeout never fires), then one zero Twist;
- ``/diff_drive_controller/cmd_vel``: the same as geometry_msgs/TwistStamped (Jazzy's
  diff_drive_controller), header stamp zero so that the controller stamps it on receipt (an old
  recorded stamp would count as a timed-out command), frame ``base_footprint``;
- ``/joint_states``: sensor_msgs/JointState at the control rate, positions and velocities by
  cubic Hermite interpolation of the plan's (exact for its piecewise-constant accelerations);
- ``/tf``: tf2_msgs/TFMessage at the control rate: world (``odom``) -> base footprint, the base
  pose integrated along the exact unicycle arc of each of the plan's own held commands
  (``base.velocities``: the planned motion), and each moving joint of
  the URDF (parent link -> child link); ``/tf_static``: the URDF's fixed joints, once;
- ``/mmplan/base_path`` and ``/mmplan/tool_path``: nav_msgs/Path of the planned base poses
  and the achieved tool poses (world frame), once, latched;
- ``/robot_description``: std_msgs/String with the URDF, once, latched (transient local).

Latched topics carry transient-local QoS metadata, so ``ros2 bag play`` offers them as
robot_state_publisher does.
"""

from __future__ import annotations

import argparse
import bisect
import math
import shutil
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from robots.frames import matrix_to_quat_xyzw, unicycle_step

Storage = Literal["mcap", "sqlite3"]
BAG_VERSION = 8   # rosbag2's metadata version 8 (Jazzy's default)
_NS = 1_000_000_000


@dataclass(frozen=True)
class BagTopics:
    """Topic names of the bag (the UR driver's and a diff-drive controller's defaults)."""

    joint_trajectory: str = "/scaled_joint_trajectory_controller/joint_trajectory"
    cmd_vel: str = "/cmd_vel"
    cmd_vel_stamped: str = "/diff_drive_controller/cmd_vel"
    joint_states: str = "/joint_states"
    tf: str = "/tf"
    tf_static: str = "/tf_static"
    base_path: str = "/mmplan/base_path"
    tool_path: str = "/mmplan/tool_path"
    robot_description: str = "/robot_description"


def _qos(durability: QosDurability, depth: int) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=depth, reliability=QosReliability.RELIABLE,
               durability=durability, deadline=zero, lifespan=zero,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
               avoid_ros_namespace_conventions=False)


QOS_STREAM = _qos(QosDurability.VOLATILE, 10)
QOS_LATCHED = _qos(QosDurability.TRANSIENT_LOCAL, 1)


# ----------------------------------------------------------------- sampling the plan in time


def _seconds(d: dict[str, int]) -> float:
    return d["sec"] + d["nanosec"] / _NS


def control_times(t_end_s: float, rate_hz: float, extra_s: list[float] = ()) -> np.ndarray:
    """Times (s from the plan's start) every 1/rate_hz from 0 through t_end_s, with t_end_s and
    ``extra_s`` (e.g. each command's own time) added, sorted and unique."""
    count = int(math.floor(t_end_s * rate_hz + 1e-9)) + 1
    grid = {round(k / rate_hz, 9) for k in range(count)}
    return np.array(sorted(grid | {round(t, 9) for t in extra_s} | {round(t_end_s, 9)}))


def _interval(t_rel_s: np.ndarray, t_s: float) -> int:
    """Index k of the sample interval [t_k, t_k+1) holding t_s (the last one at the end)."""
    return min(max(bisect.bisect_right(t_rel_s.tolist(), t_s) - 1, 0), t_rel_s.size - 2)


def hermite_joints(t_rel_s: np.ndarray, q_rad: np.ndarray, qdot_rad_s: np.ndarray,
                   t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (rad) and rates (rad/s) at t_s by cubic Hermite through the samples'."""
    k = _interval(t_rel_s, t_s)
    h = t_rel_s[k + 1] - t_rel_s[k]
    s = (t_s - t_rel_s[k]) / h
    p0, p1, m0, m1 = q_rad[k], q_rad[k + 1], qdot_rad_s[k] * h, qdot_rad_s[k + 1] * h
    pos = ((2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * m0
           + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * m1)
    vel = ((6 * s**2 - 6 * s) * p0 + (3 * s**2 - 4 * s + 1) * m0
           + (-6 * s**2 + 6 * s) * p1 + (3 * s**2 - 2 * s) * m1) / h
    return pos, vel


def base_pose_at(t_rel_s: np.ndarray, poses_world: np.ndarray, cmd: np.ndarray,
                 t_s: float) -> np.ndarray:
    """Base pose (x m, y m, phi rad; world) at t_s: sample k's pose moved along the exact arc of
    command k (v, omega) held since t_k."""
    k = min(bisect.bisect_right(t_rel_s.tolist(), t_s) - 1, t_rel_s.size - 1)
    k = max(k, 0)
    return unicycle_step(poses_world[k], cmd[k, 0], cmd[k, 1], t_s - t_rel_s[k])


def command_at(t_cmd_s: list[float], commands: list[tuple[float, float]],
               t_s: float) -> tuple[float, float]:
    """The latest base command (v m/s, omega rad/s) with time_from_start <= t_s."""
    k = bisect.bisect_right(t_cmd_s, t_s + 1e-12) - 1
    return commands[k] if k >= 0 else (0.0, 0.0)


# ------------------------------------------------------------------------ URDF kinematics


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: parent -> child at ``origin`` (4x4), turning about ``axis`` if it moves."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


def _rotation(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation matrix of angle_rad about the unit axis (Rodrigues)."""
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1 - math.cos(angle_rad)) * K @ K


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: Rz(yaw) Ry(pitch) Rx(roll)."""
    ex, ey, ez = np.eye(3)
    return _rotation(ez, yaw) @ _rotation(ey, pitch) @ _rotation(ex, roll)


def _floats(text: str | None, default: str = "0 0 0") -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def urdf_joints(urdf_text: str) -> list[UrdfJoint]:
    """The URDF's joints in file order (parents before children in this project's URDFs)."""
    joints = []
    for j in ET.fromstring(urdf_text).iter("joint"):
        origin = j.find("origin")
        T = np.eye(4)
        if origin is not None:
            T[:3, :3] = _rpy(*_floats(origin.get("rpy")))
            T[:3, 3] = _floats(origin.get("xyz"))
        axis = j.find("axis")
        joints.append(UrdfJoint(j.get("name"), j.get("type"), j.find("parent").get("link"),
                                j.find("child").get("link"), T,
                                _floats(axis.get("xyz") if axis is not None else None, "1 0 0")))
    return joints


def joint_transform(joint: UrdfJoint, q_rad: float = 0.0) -> np.ndarray:
    """Parent -> child transform (4x4) of a URDF joint at angle q_rad (revolute or fixed)."""
    if joint.kind == "fixed":
        return joint.origin
    motion = np.eye(4)
    motion[:3, :3] = _rotation(joint.axis, q_rad)
    return joint.origin @ motion


# ------------------------------------------------------------------------------- messages


class _Messages:
    """Builders of the Jazzy message objects the bag holds."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.t = self.store.types

    def time(self, t_ns: int) -> Any:
        return self.t["builtin_interfaces/msg/Time"](sec=t_ns // _NS, nanosec=t_ns % _NS)

    def header(self, t_ns: int, frame_id: str) -> Any:
        return self.t["std_msgs/msg/Header"](stamp=self.time(t_ns), frame_id=frame_id)

    def vec3(self, x: float, y: float, z: float) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def twist(self, v_m_s: float, omega_rad_s: float) -> Any:
        return self.t["geometry_msgs/msg/Twist"](linear=self.vec3(v_m_s, 0, 0),
                                                  angular=self.vec3(0, 0, omega_rad_s))

    def twist_stamped(self, v_m_s: float, omega_rad_s: float, frame_id: str) -> Any:
        return self.t["geometry_msgs/msg/TwistStamped"](header=self.header(0, frame_id),
                                                         twist=self.twist(v_m_s, omega_rad_s))

    def pose(self, xyz: np.ndarray, quat_xyzw: np.ndarray) -> Any:
        g = self.t
        return g["geometry_msgs/msg/Pose"](
            position=g["geometry_msgs/msg/Point"](x=float(xyz[0]), y=float(xyz[1]),
                                                  z=float(xyz[2])),
            orientation=self.quaternion(quat_xyzw))

    def quaternion(self, q: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]),
                                                       z=float(q[2]), w=float(q[3]))

    def transform(self, t_ns: int, parent: str, child: str, T: np.ndarray) -> Any:
        g = self.t
        tf = g["geometry_msgs/msg/Transform"](translation=self.vec3(*T[:3, 3]),
                                              rotation=self.quaternion(
                                                  matrix_to_quat_xyzw(T[:3, :3])))
        return g["geometry_msgs/msg/TransformStamped"](header=self.header(t_ns, parent),
                                                       child_frame_id=child, transform=tf)

    def tf_message(self, transforms: list[Any]) -> Any:
        return self.t["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def path(self, t0_ns: int, frame_id: str, stamps_ns: list[int], xyz: np.ndarray,
             quat_xyzw: np.ndarray) -> Any:
        ps = self.t["geometry_msgs/msg/PoseStamped"]
        poses = [ps(header=self.header(t, frame_id), pose=self.pose(p, q))
                 for t, p, q in zip(stamps_ns, xyz, quat_xyzw, strict=True)]
        return self.t["nav_msgs/msg/Path"](header=self.header(t0_ns, frame_id), poses=poses)

    def joint_state(self, t_ns: int, names: list[str], q_rad: np.ndarray,
                    qdot_rad_s: np.ndarray) -> Any:
        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(t_ns, ""), name=list(names),
            position=np.asarray(q_rad, dtype=np.float64),
            velocity=np.asarray(qdot_rad_s, dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64))

    def joint_trajectory(self, traj: dict[str, Any]) -> Any:
        g = self.t
        points = [g["trajectory_msgs/msg/JointTrajectoryPoint"](
            positions=np.asarray(p["positions"], dtype=np.float64),
            velocities=np.asarray(p.get("velocities") or [], dtype=np.float64),
            accelerations=np.asarray(p.get("accelerations") or [], dtype=np.float64),
            effort=np.asarray(p.get("effort") or [], dtype=np.float64),
            time_from_start=g["builtin_interfaces/msg/Duration"](
                sec=int(p["time_from_start"]["sec"]),
                nanosec=int(p["time_from_start"]["nanosec"])))
            for p in traj["points"]]
        return g["trajectory_msgs/msg/JointTrajectory"](
            header=self.header(0, traj.get("header", {}).get("frame_id", "")),
            joint_names=list(traj["joint_names"]), points=points)

    def string(self, text: str) -> Any:
        return self.t["std_msgs/msg/String"](data=text)


# ----------------------------------------------------------------------------- the writer


@dataclass
class _PlanArrays:
    """The plan answer's rows as arrays; times from its first sample."""

    t_rel_s: np.ndarray
    q_rad: np.ndarray
    qdot_rad_s: np.ndarray
    base_pose_world: np.ndarray
    base_cmd: np.ndarray
    ee_position_world_m: np.ndarray
    ee_orientation_xyzw: np.ndarray
    joint_names: list[str]

    @classmethod
    def of(cls, plan: dict[str, Any]) -> _PlanArrays:
        """The rows of ``plan``; PlanFileError naming the field that is missing, of the wrong
        shape, not finite, or (times) not strictly increasing."""
        names = _field(plan, "ros.joint_trajectory.joint_names")
        if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
            raise PlanFileError("ros.joint_trajectory.joint_names", "must be a list of names")
        t = _rows(plan, "times", None)
        if t.ndim != 1 or t.size < 2 or not (np.diff(t) > 0).all():
            raise PlanFileError("times", "must be at least 2 strictly increasing time stamps")
        rows = [_rows(plan, f, w, t.size) for f, w in (
            ("joints.positions", len(names)), ("joints.velocities", len(names)),
            ("base.poses", 3), ("base.velocities", 2), ("end_effector.positions", 3),
            ("end_effector.orientations", 4))]
        return cls(t - t[0], *rows, list(names))


def check_ros_messages(plan: dict[str, Any], n_joints: int) -> None:
    """PlanFileError unless ``ros.joint_trajectory.points`` and ``ros.base_commands`` are
    non-empty lists of well-formed entries (positions of ``n_joints`` numbers, durations of
    whole sec / nanosec, twists of numbers)."""
    for dotted in ("ros.joint_trajectory.points", "ros.base_commands"):
        entries = _field(plan, dotted)
        if not (isinstance(entries, list) and entries):
            raise PlanFileError(dotted, "must be a non-empty list")
        for k, entry in enumerate(entries):
            try:
                d = entry["time_from_start"]
                ok = isinstance(d["sec"], int) and isinstance(d["nanosec"], int)
                if dotted.endswith("points"):
                    ok = ok and np.asarray(entry["positions"], dtype=float).shape == (n_joints,)
                else:
                    ok = ok and all(isinstance(v, (int, float)) and math.isfinite(v) for v in (
                        entry["twist"]["linear"]["x"], entry["twist"]["angular"]["z"]))
            except (KeyError, TypeError, ValueError):
                ok = False
            if not ok:
                raise PlanFileError(f"{dotted}.{k}", "is not a point / command as mmplan "
                                    "answers them")


class PlanFileError(ValueError):
    """A plan file that cannot be written as a bag: which field, and why."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field


def _field(plan: dict[str, Any], dotted: str) -> Any:
    node: Any = plan
    for key in dotted.split("."):
        if not isinstance(node, dict) or key not in node:
            raise PlanFileError(dotted, "missing")
        node = node[key]
    return node


def _rows(plan: dict[str, Any], dotted: str, width: int | None, n_rows: int | None = None
          ) -> np.ndarray:
    """The field as a float array of ``n_rows`` rows of ``width`` (None: a flat list), all
    finite."""
    value = _field(plan, dotted)
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PlanFileError(dotted, "must be numbers (a list of rows of equal length)") \
            from None
    shape_ok = a.ndim == 1 if width is None else (a.ndim == 2 and a.shape[1] == width)
    if not shape_ok or (n_rows is not None and a.shape[0] != n_rows):
        want = "a list of numbers" if width is None else f"{n_rows} rows of {width} numbers"
        raise PlanFileError(dotted, f"must be {want}, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise PlanFileError(dotted, "must be finite (no null, NaN or infinity)")
    return a


def _yaw_quaternions(phi_rad: np.ndarray) -> np.ndarray:
    half = 0.5 * np.asarray(phi_rad, dtype=float)
    return np.stack([np.zeros_like(half), np.zeros_like(half), np.sin(half), np.cos(half)], -1)


def _planar(pose_world: np.ndarray) -> np.ndarray:
    """4x4 transform of a base pose (x, y, phi) on the floor."""
    T = np.eye(4)
    T[:3, :3] = _rotation(np.array([0.0, 0.0, 1.0]), float(pose_world[2]))
    T[:2, 3] = pose_world[:2]
    return T


class _BagWriter:
    """Connections by topic and a write(topic, t_ns, message) that serialises as CDR."""

    def __init__(self, writer: Writer, msgs: _Messages) -> None:
        self.writer, self.msgs, self.conns = writer, msgs, {}
        self.counts: dict[str, int] = {}

    def add(self, topic: str, msgtype: str, qos: Qos = QOS_STREAM) -> None:
        self.conns[topic] = self.writer.add_connection(
            topic, msgtype, typestore=self.msgs.store, offered_qos_profiles=[qos])
        self.counts[topic] = 0

    def write(self, topic: str, t_ns: int, message: Any) -> None:
        conn = self.conns[topic]
        self.writer.write(conn, t_ns, self.msgs.store.serialize_cdr(message, conn.msgtype))
        self.counts[topic] += 1


def write_bag(plan: dict[str, Any], out_dir: Path, storage: Storage = "mcap",
              robot_urdf_text: str | None = None, *, rate_hz: float = 50.0,
              start_ns: int | None = None, world_frame: str | None = None,
              topics: BagTopics = BagTopics()) -> dict[str, int]:
    """Write the plan (the JSON answer of POST /plan) as a ROS 2 bag in ``out_dir`` (a new
    folder); returns the message count per topic.

    ``start_ns`` is the bag time (ns since the epoch) of the plan's first sample, default now;
    ``world_frame`` the frame of poses and paths, default the answer's ``ros.world_frame_id``
    (or ``ros.frame_id``) or ``odom``; without ``robot_urdf_text`` there is no
    /robot_description and /tf has the base alone."""
    arrays = _PlanArrays.of(plan)
    check_ros_messages(plan, len(arrays.joint_names))  # before the folder is made
    t0_ns = time.time_ns() if start_ns is None else int(start_ns)
    ros = plan["ros"]
    world = world_frame or ros.get("world_frame_id") or ros.get("frame_id") or "odom"
    base = ros.get("base_frame_id") or "base_footprint"
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    msgs = _Messages()
    with Writer(Path(out_dir), version=BAG_VERSION, storage_plugin=plugin) as writer:
        bag = _BagWriter(writer, msgs)
        _write_once(bag, plan, arrays, t0_ns, world, robot_urdf_text, topics)
        _write_commands(bag, ros["base_commands"], t0_ns, base, rate_hz, topics)
        _write_states(bag, arrays, t0_ns, world, base, robot_urdf_text, rate_hz, topics)
    return bag.counts


def _write_once(bag: _BagWriter, plan: dict[str, Any], a: _PlanArrays, t0_ns: int,
                world: str, urdf: str | None, topics: BagTopics) -> None:
    """The trajectory, the two paths and the robot description, all at the start."""
    m = bag.msgs
    bag.add(topics.joint_trajectory, "trajectory_msgs/msg/JointTrajectory")
    bag.write(topics.joint_trajectory, t0_ns, m.joint_trajectory(plan["ros"]["joint_trajectory"]))
    stamps = [t0_ns + round(t * _NS) for t in a.t_rel_s]
    base_xyz = np.column_stack([a.base_pose_world[:, :2], np.zeros(len(stamps))])
    base_quat = _yaw_quaternions(a.base_pose_world[:, 2])
    for topic, xyz, quat in ((topics.base_path, base_xyz, base_quat),
                             (topics.tool_path, a.ee_position_world_m, a.ee_orientation_xyzw)):
        bag.add(topic, "nav_msgs/msg/Path", QOS_LATCHED)
        bag.write(topic, t0_ns, m.path(t0_ns, world, stamps, xyz, quat))
    if urdf is not None:
        bag.add(topics.robot_description, "std_msgs/msg/String", QOS_LATCHED)
        bag.write(topics.robot_description, t0_ns, m.string(urdf))


def _write_commands(bag: _BagWriter, base_commands: list[dict[str, Any]], t0_ns: int,
                    base_frame: str, rate_hz: float, topics: BagTopics) -> None:
    """Twist and TwistStamped: each command at its stamp, held at rate_hz, then a zero."""
    t_cmd = [_seconds(c["time_from_start"]) for c in base_commands]
    cmds = [(c["twist"]["linear"]["x"], c["twist"]["angular"]["z"]) for c in base_commands]
    bag.add(topics.cmd_vel, "geometry_msgs/msg/Twist")
    bag.add(topics.cmd_vel_stamped, "geometry_msgs/msg/TwistStamped")
    ticks = list(control_times(t_cmd[-1], rate_hz, t_cmd))
    for t_s, (v, w) in [*((t, command_at(t_cmd, cmds, t)) for t in ticks),
                        (ticks[-1] + 1.0 / rate_hz, (0.0, 0.0))]:
        t_ns = t0_ns + round(t_s * _NS)
        bag.write(topics.cmd_vel, t_ns, bag.msgs.twist(v, w))
        bag.write(topics.cmd_vel_stamped, t_ns, bag.msgs.twist_stamped(v, w, base_frame))


def _write_states(bag: _BagWriter, a: _PlanArrays, t0_ns: int, world: str, base: str,
                  urdf: str | None, rate_hz: float, topics: BagTopics) -> None:
    """/joint_states and /tf at rate_hz; /tf_static once."""
    m = bag.msgs
    joints = urdf_joints(urdf) if urdf else []
    fixed = [j for j in joints if j.kind == "fixed"]
    moving = {j.name: j for j in joints if j.kind != "fixed"}
    bag.add(topics.joint_states, "sensor_msgs/msg/JointState")
    bag.add(topics.tf, "tf2_msgs/msg/TFMessage")
    if fixed:
        bag.add(topics.tf_static, "tf2_msgs/msg/TFMessage", QOS_LATCHED)
        bag.write(topics.tf_static, t0_ns, m.tf_message(
            [m.transform(t0_ns, j.parent, j.child, j.origin) for j in fixed]))
    for t_s in control_times(float(a.t_rel_s[-1]), rate_hz):
        t_ns = t0_ns + round(float(t_s) * _NS)
        q, qd = hermite_joints(a.t_rel_s, a.q_rad, a.qdot_rad_s, float(t_s))
        bag.write(topics.joint_states, t_ns, m.joint_state(t_ns, a.joint_names, q, qd))
        pose = base_pose_at(a.t_rel_s, a.base_pose_world, a.base_cmd, float(t_s))
        tfs = [m.transform(t_ns, world, base, _planar(pose))]
        for name, angle in zip(a.joint_names, q, strict=True):
            joint = _urdf_joint_of(moving, name)
            if joint is not None:
                tfs.append(m.transform(t_ns, joint.parent, joint.child,
                                       joint_transform(joint, float(angle))))
        bag.write(topics.tf, t_ns, m.tf_message(tfs))


def _urdf_joint_of(moving: dict[str, UrdfJoint], name: str) -> UrdfJoint | None:
    """The URDF joint a plan's joint name means: itself, or with a tf_prefix ('ur_elbow_joint',
    'arm/elbow_joint') in front of the URDF's name."""
    if name in moving:
        return moving[name]
    return next((j for n, j in moving.items() if name.endswith(n)), None)


# --------------------------------------------------------------------------------- the CLI


def _robot_urdf(plan: dict[str, Any]) -> str | None:
    from robots.spec import UnknownRobotError, get_robot

    try:
        return get_robot(plan.get("robot", "ur5e_mir100")).urdf_path.read_text()
    except (UnknownRobotError, OSError):
        return None


def _export(args: argparse.Namespace) -> int:
    from app.cli import read_json  # the CLI's reading rules: exit 2 naming the file

    plan = read_json(args.plan, "plan")
    if not isinstance(plan, dict) or "ros" not in plan:
        status = plan.get("status") if isinstance(plan, dict) else None
        print(f"{args.plan}: not a plan (no 'ros' field; status {status!r})")
        return 2
    out = Path(args.bag)
    existed = out.exists()
    try:
        counts = write_bag(plan, out, args.storage, _robot_urdf(plan), rate_hz=args.rate)
    except PlanFileError as exc:  # found before anything is written
        print(f"{args.plan}: not a plan mmplan answered: {exc}")
        return 2
    except BaseException:
        if not existed:  # no half-written bag left behind
            shutil.rmtree(out, ignore_errors=True)
        raise
    print(f"wrote {args.bag} ({args.storage}): " +
          ", ".join(f"{topic} {n}" for topic, n in counts.items()))
    return 0


MAX_RATE_HZ = 1000.0  # a control loop's rate; a million made a 20 s plan's bag fill the disk


def _rate_hz(text: str) -> float:
    """An argparse type: a rate in (0, MAX_RATE_HZ] Hz."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 < value <= MAX_RATE_HZ:
        raise argparse.ArgumentTypeError(f"must be in (0, {MAX_RATE_HZ:g}] Hz, got {text}")
    return value


def add_export_command(subparsers: argparse._SubParsersAction) -> None:
    """Register ``export PLAN.json --bag OUT [--storage mcap|sqlite3] [--rate HZ]``."""
    p = subparsers.add_parser("export", help="write a plan (JSON answer) as a ROS 2 bag")
    p.add_argument("plan", help="a plan as POST /plan answers it (JSON)")
    p.add_argument("--bag", required=True, help="the bag folder to create (must not exist)")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    p.add_argument("--rate", type=_rate_hz, default=50.0,
                   help=f"control rate of /joint_states, /tf and held /cmd_vel (Hz, at most "
                   f"{MAX_RATE_HZ:g})")
    p.set_defaults(func=_export)
