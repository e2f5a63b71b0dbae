"""Replay a plan answer the way the robot's controllers execute it, and measure what it does.

Independent of the planner: it reads the answer JSON (``times``, ``joints``, ``base``, ``ros``)
and the request JSON, and shares no code with ``solver/`` (only ``robots.spec`` for the URDF).

Arm (ros2_control's JointTrajectoryController, ``spline`` interpolation)
    Between two points the controller fits, per joint, a polynomial in the time since the first
    point: linear through positions when a point lacks velocities, the cubic Hermite through
    positions and velocities when they carry velocities only, and the quintic through positions,
    velocities and accelerations when both points carry accelerations too. Sample ``t`` belongs
    to the segment [t_i, t_i+1) (the last point is held after its time). The ROS points start at
    ``time_from_start`` 0, where the controller starts on the first point without an
    interpolation from the current state; :func:`jtc_sample` can model that approach too.

Plan's own motion
    The plan holds the returned acceleration of row k from t_k to t_k+1:
    ``q(t) = q_k + qd_k tau + qdd_k tau^2 / 2`` (tau = t - t_k). A cubic Hermite through
    positions and velocities reproduces such a piecewise-quadratic motion exactly; the quintic
    with the held accelerations at the points does not (its end acceleration is the next
    interval's, so every segment bends).

Base (a diff-drive controller)
    Each controller tick (``rate_hz``, 50 Hz, from the first time stamp on: the clock of the
    answer's command stream; or, with ``rate_hz=None``, the instants of the commands
    themselves) latches the (v, omega) command in force. The commands are either the plan's
    own rows (``base.velocities``, row k from t_k to t_k+1: ``source="plan"``) or the stream
    the answer sends to the driver (``ros.base_commands``, each entry from its
    time_from_start on: ``source="stream"``). Without a ramp the base holds the latched command
    until the next tick, an exact unicycle arc. With acceleration limits (the MiR driver's
    2.0 m/s^2 and 2.5 rad/s^2) v and omega move towards it at that rate, continuously (the
    wheels cannot jump), and hold once there; the pose is then integrated by short arcs on the
    exact mean v and omega of each sub-step (errors far below a micrometre). A step of dv
    reached by such a ramp lags by dv^2 / (2 a). The base's error against the plan's own arcs
    is measured at the base (position, heading) and at the tool: the plan's own joints carried
    by the replayed base against the same joints on the plan's arcs, which is the heading error
    times the arm's actual lever plus the position error.

Tool and tracking
    Pinocchio FK of the robot's URDF (root ``base_footprint``; the world pose of the root is the
    base (x, y, phi) about z) against the request's own interpolant: positions linear in time
    between its samples, orientations by slerp. Errors are evaluated densely (``rate_hz``, 1 kHz)
    and exactly at the request's samples.

Singularities (UR arm, DH frames)
    Wrist: |sin q5|. Elbow: |sin q3|. Shoulder: the distance of the wrist point (DH frame 5's
    origin, on the wrist 3 axis) from the plane that holds the shoulder-pan axis and the
    shoulder-lift axis, ``|a2 c2 + a3 c23 + d5 s234|``: the UR's Jacobian determinant is
    ``s3 s5 a2 a3 (a2 c2 + a3 c23 + d5 s234)`` up to sign, so the three factors are the three
    singularities. (The plain distance from the shoulder axis never reaches zero on a UR: the
    shoulder-to-wrist offset d4 keeps the wrist beside it.) Manipulability is |det J| of the
    6 x 6 tool Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation, Slerp

from robots.spec import get_robot

ARM_RATE_HZ = 1000.0
BASE_RATE_HZ = 50.0
MIR_V_ACCEL_MAX_M_S2 = 2.0
MIR_OMEGA_ACCEL_MAX_RAD_S2 = 2.5
# The JointTrajectoryController rejects a goal whose last point moves faster than this (Jazzy,
# unless allow_nonzero_velocity_at_trajectory_end): numeric_limits<float>::epsilon().
JTC_REST_SPEED_RAD_S = float(np.finfo(np.float32).eps)
WRIST, ELBOW = 4, 2  # joint indices of q5 and q3


# ---- inputs -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanMotion:
    """A plan answer's arrays (SI, world frame), one row per returned time stamp.

    ``base_cmd_world`` row k = (v, omega) held from t_k to t_k+1. ``ros_*`` are the
    JointTrajectory points on the answer's clock (``times[0]`` + time_from_start);
    ``ros_qdd_rad_s2`` is None when the points carry no accelerations, ``ros_qd_rad_s`` None
    when they carry no velocities. ``stream_t_s`` / ``stream_cmd`` (M,) / (M, 2): the base
    command stream sent to the driver (``ros.base_commands``, each (v, omega) from its instant
    on, answer's clock); None when the answer has none.
    """

    robot: str
    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    base_pose_world: np.ndarray
    base_cmd_world: np.ndarray
    ros_t_s: np.ndarray
    ros_q_rad: np.ndarray
    ros_qd_rad_s: np.ndarray | None
    ros_qdd_rad_s2: np.ndarray | None
    stream_t_s: np.ndarray | None = None
    stream_cmd: np.ndarray | None = None


def _duration_s(d: dict[str, Any]) -> float:
    return float(d.get("sec", 0)) + float(d.get("nanosec", 0)) * 1e-9


def _field(points: list[dict[str, Any]], name: str) -> np.ndarray | None:
    rows = [p.get(name) or [] for p in points]
    if any(len(r) == 0 for r in rows):
        return None  # the controller needs the field on both points of a segment
    return np.asarray(rows, dtype=float)


def motion_from_answer(answer: dict[str, Any]) -> PlanMotion:
    """The :class:`PlanMotion` of a plan answer (the JSON the service returns)."""
    t = np.asarray(answer["times"], dtype=float)
    joints, base = answer["joints"], answer["base"]
    points = answer["ros"]["joint_trajectory"]["points"]
    ros_t = t[0] + np.array([_duration_s(p["time_from_start"]) for p in points])
    stream = answer["ros"].get("base_commands") or []
    stream_t = (t[0] + np.array([_duration_s(c["time_from_start"]) for c in stream])
                if stream else None)
    stream_cmd = (np.array([[c["twist"]["linear"]["x"], c["twist"]["angular"]["z"]]
                            for c in stream], dtype=float) if stream else None)
    return PlanMotion(
        robot=str(answer.get("robot", "ur5e_mir100")), t_s=t,
        q_rad=np.asarray(joints["positions"], dtype=float),
        qd_rad_s=np.asarray(joints["velocities"], dtype=float),
        qdd_rad_s2=np.asarray(joints["accelerations"], dtype=float),
        base_pose_world=np.asarray(base["poses"], dtype=float),
        base_cmd_world=np.asarray(base["velocities"], dtype=float),
        ros_t_s=ros_t, ros_q_rad=np.asarray([p["positions"] for p in points], dtype=float),
        ros_qd_rad_s=_field(points, "velocities"), ros_qdd_rad_s2=_field(points, "accelerations"),
        stream_t_s=stream_t, stream_cmd=stream_cmd)


@dataclass(frozen=True)
class Reference:
    """The request's path and its interpolant: linear positions, slerp orientations (world).

    ``mode``: "full" (the whole rotation), "tool_axis" (tool z only) or "free" (none).
    """

    t_s: np.ndarray
    positions_world_m: np.ndarray
    rotations_world: np.ndarray | None
    mode: str
    position_tolerance_m: float = 1e-3
    orientation_tolerance_deg: float = 0.5

    def positions_at(self, t_s: np.ndarray) -> np.ndarray:
        """(M, 3) linearly interpolated positions at ``t_s`` (clamped to the path's span)."""
        tq = np.clip(t_s, self.t_s[0], self.t_s[-1])
        return np.column_stack([np.interp(tq, self.t_s, self.positions_world_m[:, i])
                                for i in range(3)])

    def rotations_at(self, t_s: np.ndarray) -> np.ndarray:
        """(M, 3, 3) slerped rotations at ``t_s``; requires orientations."""
        assert self.rotations_world is not None
        slerp = Slerp(self.t_s, Rotation.from_matrix(self.rotations_world))
        return slerp(np.clip(t_s, self.t_s[0], self.t_s[-1])).as_matrix()


def reference_from_request(request: dict[str, Any]) -> Reference:
    """The :class:`Reference` of a plan request (orientation mode defaults as the service's)."""
    traj = request["trajectory"]
    quats = traj.get("orientations")
    mode = request.get("orientation") or ("full" if quats is not None else "free")
    rot = Rotation.from_quat(np.asarray(quats, dtype=float)).as_matrix() if quats else None
    tracking = request.get("tracking") or {}
    return Reference(
        t_s=np.asarray(traj["times"], dtype=float),
        positions_world_m=np.asarray(traj["positions"], dtype=float),
        rotations_world=rot if mode != "free" else None, mode=mode,
        position_tolerance_m=float(tracking.get("position_tolerance_m") or 1e-3),
        orientation_tolerance_deg=float(tracking.get("orientation_tolerance_deg") or 0.5))


def dense_times(t0_s: float, t1_s: float, rate_hz: float = ARM_RATE_HZ) -> np.ndarray:
    """Instants ``t0 + j / rate`` up to ``t1`` (inclusive), the controller's update grid."""
    n = int(math.floor((t1_s - t0_s) * rate_hz + 1e-6))
    return t0_s + np.arange(n + 1) / rate_hz


# ---- arm --------------------------------------------------------------------------------------
def _segments(t_points_s: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment index i with t_i <= t < t_i+1 (the last segment also holds t_N) and tau."""
    i = np.clip(np.searchsorted(t_points_s, t_s, side="right") - 1, 0, t_points_s.size - 2)
    tau = np.clip(t_s - t_points_s[i], 0.0, (t_points_s[i + 1] - t_points_s[i]))
    return i, tau


def jtc_sample(t_points_s: np.ndarray, q_rad: np.ndarray, qd_rad_s: np.ndarray | None,
               qdd_rad_s2: np.ndarray | None, t_s: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Set points (q, qd, qdd), each (M, n), of the JointTrajectoryController at ``t_s``.

    The segment rule follows the fields the points carry (module docstring); before the first
    point the first point is held (its time is the trajectory's start), after the last the
    last position is held at rest.
    """
    tp = np.asarray(t_points_s, dtype=float)
    t_s = np.asarray(t_s, dtype=float)
    i, tau = _segments(tp, t_s)
    T = (tp[i + 1] - tp[i])[:, None]
    s = tau[:, None]
    p0, p1 = q_rad[i], q_rad[i + 1]
    if qd_rad_s is None:
        c = [p0, (p1 - p0) / T]
    elif qdd_rad_s2 is None:
        v0, v1 = qd_rad_s[i], qd_rad_s[i + 1]
        c = [p0, v0, (3 * (p1 - p0) - (2 * v0 + v1) * T) / T**2,
             (2 * (p0 - p1) + (v0 + v1) * T) / T**3]
    else:
        v0, v1, a0, a1 = qd_rad_s[i], qd_rad_s[i + 1], qdd_rad_s2[i], qdd_rad_s2[i + 1]
        c = [p0, v0, 0.5 * a0,
             (20 * (p1 - p0) - (12 * v0 + 8 * v1) * T - (3 * a0 - a1) * T**2) / (2 * T**3),
             (30 * (p0 - p1) + (16 * v0 + 14 * v1) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4),
             (12 * (p1 - p0) - 6 * (v0 + v1) * T - (a0 - a1) * T**2) / (2 * T**5)]
    q, qd, qdd = _polyval(c, s)
    before, after = t_s < tp[0], t_s > tp[-1]
    q[before], q[after] = q_rad[0], q_rad[-1]
    qd[after], qdd[after] = 0.0, 0.0
    if qd_rad_s is not None:
        qd[before] = qd_rad_s[0]
    return q, qd, qdd


def _polyval(c: list[np.ndarray], s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, first and second derivative of sum_k c_k s^k (Horner)."""
    q = np.zeros_like(c[0] * s)
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for k in range(len(c) - 1, -1, -1):
        qdd = qdd * s + 2 * qd
        qd = qd * s + q
        q = q * s + c[k]
    return q, qd, qdd


def plan_own_sample(motion: PlanMotion, t_s: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plan's own continuous motion (held accelerations) at ``t_s``: (q, qd, qdd)."""
    i, tau = _segments(motion.t_s, np.asarray(t_s, dtype=float))
    s = tau[:, None]
    a = motion.qdd_rad_s2[i]
    return (motion.q_rad[i] + motion.qd_rad_s[i] * s + 0.5 * a * s * s,
            motion.qd_rad_s[i] + a * s, a.copy())


def controller_sample(motion: PlanMotion, t_s: np.ndarray, rule: str = "auto"
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The JTC's set points at ``t_s`` from the answer's ROS points.

    ``rule``: "auto" (as the points say), "cubic" (accelerations dropped), "quintic" (the points'
    accelerations, the plan's held ones when the points have none).
    """
    qd = motion.ros_qd_rad_s
    qdd = motion.ros_qdd_rad_s2
    if rule == "cubic":
        qdd = None
    elif rule == "quintic":
        qdd = qdd if qdd is not None else motion.qdd_rad_s2
    elif rule != "auto":
        raise ValueError(f"rule must be auto, cubic or quintic, got {rule!r}")
    return jtc_sample(motion.ros_t_s, motion.ros_q_rad, qd, qdd, t_s)


# ---- base -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BaseController:
    """A diff-drive base controller: tick rate (None: the commands' own instants), ramps, and
    the phase of its ticks after the first time stamp (``tick_offset_s``, in [0, 1 / rate):
    a driver whose clock is not the stream's; the first command is in force until its first
    tick)."""

    rate_hz: float | None = BASE_RATE_HZ
    v_accel_max_m_s2: float | None = None
    omega_accel_max_rad_s2: float | None = None
    tick_offset_s: float = 0.0

    @property
    def ramped(self) -> bool:
        return self.v_accel_max_m_s2 is not None or self.omega_accel_max_rad_s2 is not None


EXACT_BASE = BaseController(rate_hz=None)
TICKED_BASE = BaseController()
MIR_RAMPED_BASE = BaseController(BASE_RATE_HZ, MIR_V_ACCEL_MAX_M_S2, MIR_OMEGA_ACCEL_MAX_RAD_S2)


def _ramp_integral(u0: np.ndarray, target: np.ndarray, rate: float, s: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Value and integral over [0, s] of u ramping from u0 to ``target`` at ``rate``."""
    if not math.isfinite(rate):
        return np.where(s > 0, target, u0), target * s
    d = target - u0
    t_reach = np.abs(d) / rate
    sgn = np.sign(d)
    s_r = np.minimum(s, t_reach)
    value = u0 + sgn * rate * s_r
    integral = u0 * s_r + 0.5 * sgn * rate * s_r**2 + target * (s - s_r)
    return value, integral


def _tick_starts(t_plan_s: np.ndarray, ctrl: BaseController, t_end_s: float) -> np.ndarray:
    if ctrl.rate_hz is None:
        return np.asarray(t_plan_s, dtype=float)
    t0 = float(t_plan_s[0])
    ticks = dense_times(t0 + ctrl.tick_offset_s, t_end_s, ctrl.rate_hz)
    return ticks if ctrl.tick_offset_s == 0.0 else np.concatenate([[t0], ticks])


def _arc(pose: np.ndarray, dist: np.ndarray, dphi: np.ndarray) -> np.ndarray:
    """Poses (K, 3) after arcs of length ``dist`` turning ``dphi`` from ``pose`` (K, 3)."""
    u = 0.5 * dphi
    sinc = np.where(np.abs(u) < 1e-6, 1.0 - u * u / 6.0, np.sin(u) / np.where(u == 0, 1.0, u))
    chord = dist * sinc
    return np.column_stack([pose[:, 0] + chord * np.cos(pose[:, 2] + u),
                            pose[:, 1] + chord * np.sin(pose[:, 2] + u), pose[:, 2] + dphi])


@dataclass(frozen=True)
class BaseReplay:
    """A base replayed at instants ``t_s``: poses (M, 3) and applied (v, omega) (M, 2)."""

    t_s: np.ndarray
    pose_world: np.ndarray
    velocity: np.ndarray


def base_commands(motion: PlanMotion, source: str = "plan") -> tuple[np.ndarray, np.ndarray]:
    """(instants (M,), commands (M, 2)) of the base: each (v, omega) in force from its instant.

    ``source``: "plan" (the plan's rows, ``base.velocities``) or "stream" (the answer's
    ``ros.base_commands``; ValueError when it has none).
    """
    if source == "plan":
        return motion.t_s, motion.base_cmd_world
    if source != "stream":
        raise ValueError(f"source must be plan or stream, got {source!r}")
    if motion.stream_t_s is None or motion.stream_cmd is None:
        raise ValueError("the answer carries no base command stream (ros.base_commands)")
    return motion.stream_t_s, motion.stream_cmd


def replay_base(motion: PlanMotion, t_s: np.ndarray, ctrl: BaseController = TICKED_BASE,
                from_rest: bool = False, substeps: int = 16, source: str = "plan"
                ) -> BaseReplay:
    """Poses and velocities of the base under ``ctrl`` at ``t_s`` (inside the plan's span),
    driven by the commands of ``source`` (:func:`base_commands`).

    A ramped base starts at the first command (moving as planned) or, ``from_rest``, standing.
    """
    t_s = np.asarray(t_s, dtype=float)
    t_cmd, cmd = base_commands(motion, source)
    ticks = _tick_starts(t_cmd, ctrl, float(max(t_s.max(), motion.t_s[-1])))
    k = np.clip(np.searchsorted(t_cmd, ticks + 1e-9, side="right") - 1, 0, t_cmd.size - 1)
    latched = cmd[k]
    rates = (ctrl.v_accel_max_m_s2 or math.inf, ctrl.omega_accel_max_rad_s2 or math.inf)
    vel0 = np.zeros(2) if from_rest else latched[0].astype(float)
    seg_len = np.append(np.diff(ticks), 0.0)
    starts_vel = _tick_velocities(vel0, latched, rates, seg_len)
    starts_pose = _tick_poses(motion.base_pose_world[0].astype(float), starts_vel, latched,
                              rates, seg_len, substeps)
    j = np.clip(np.searchsorted(ticks, t_s + 1e-12, side="right") - 1, 0, ticks.size - 1)
    p, v = _advance(starts_pose[j], starts_vel[j], latched[j], rates, t_s - ticks[j], substeps)
    return BaseReplay(t_s=t_s, pose_world=p, velocity=v)


def _tick_velocities(vel0: np.ndarray, latched: np.ndarray, rates: tuple[float, float],
                     seg_len_s: np.ndarray) -> np.ndarray:
    """(v, omega) at each tick's start (T, 2): from ``vel0``, each tick ramping towards its
    latched command for its length. A scalar loop (one tick depends on the last), with
    :func:`_ramp_integral`'s arithmetic."""
    out = np.empty((latched.shape[0], 2))
    for c in (0, 1):
        u, rate = float(vel0[c]), rates[c]
        for j, (target, s) in enumerate(zip(latched[:, c].tolist(), seg_len_s.tolist(),
                                            strict=True)):
            out[j, c] = u
            if not math.isfinite(rate):
                u = target if s > 0 else u
                continue
            d = target - u
            sgn = (d > 0) - (d < 0)
            u = u + sgn * rate * min(s, abs(d) / rate)
    return out


def _tick_poses(pose0: np.ndarray, starts_vel: np.ndarray, latched: np.ndarray,
                rates: tuple[float, float], seg_len_s: np.ndarray, substeps: int) -> np.ndarray:
    """Base poses (T, 3) at each tick's start: every tick's ``substeps`` arcs (one exact arc
    without ramps) chained from ``pose0``, as :func:`_advance` chains them, with the headings
    and positions summed in one pass each (the same additions in the same order)."""
    if not (math.isfinite(rates[0]) or math.isfinite(rates[1])):
        dist, dphi = latched[:, 0:1] * seg_len_s[:, None], latched[:, 1:2] * seg_len_s[:, None]
    else:
        ints = [np.zeros((seg_len_s.size, substeps + 1)) for _ in (0, 1)]
        for m in range(1, substeps + 1):
            sm = seg_len_s * m / substeps
            for c in (0, 1):
                ints[c][:, m] = _ramp_integral(starts_vel[:, c], latched[:, c], rates[c], sm)[1]
        dist, dphi = (np.diff(i, axis=1) for i in ints)
    u = 0.5 * dphi.ravel()
    sinc = np.where(np.abs(u) < 1e-6, 1.0 - u * u / 6.0, np.sin(u) / np.where(u == 0, 1.0, u))
    chord = dist.ravel() * sinc
    phi = np.cumsum(np.concatenate([[pose0[2]], dphi.ravel()]))
    x = np.cumsum(np.concatenate([[pose0[0]], chord * np.cos(phi[:-1] + u)]))
    y = np.cumsum(np.concatenate([[pose0[1]], chord * np.sin(phi[:-1] + u)]))
    step = dist.shape[1]
    return np.column_stack([x[:-1:step], y[:-1:step], phi[:-1:step]])


def _advance(pose: np.ndarray, vel: np.ndarray, target: np.ndarray,
             rates: tuple[float, float], s: np.ndarray, substeps: int
             ) -> tuple[np.ndarray, np.ndarray]:
    """Integrate K bases over their own ``s`` (K,) from (pose, vel) towards ``target``."""
    if not (math.isfinite(rates[0]) or math.isfinite(rates[1])):
        dist, dphi = target[:, 0] * s, target[:, 1] * s  # held command: one exact arc
        return _arc(pose, dist, dphi), np.where(s[:, None] > 0, target, vel)
    out = pose.copy()
    prev = [np.zeros_like(s), np.zeros_like(s)]
    for m in range(1, substeps + 1):
        sm = s * m / substeps
        ints = [_ramp_integral(vel[:, c], target[:, c], rates[c], sm)[1] for c in (0, 1)]
        out = _arc(out, ints[0] - prev[0], ints[1] - prev[1])
        prev = ints
    v_end = np.column_stack([_ramp_integral(vel[:, c], target[:, c], rates[c], s)[0]
                             for c in (0, 1)])
    return out, v_end


# ---- kinematics -------------------------------------------------------------------------------
class ToolKinematics:
    """Pinocchio FK of a robot's URDF: the tool frame in the base frame and in the world."""

    def __init__(self, robot: str) -> None:
        spec = get_robot(robot)
        self.model = pin.buildModelFromUrdf(str(spec.urdf_path))
        self.data = self.model.createData()
        self.tool_id = self.model.getFrameId(spec.ee_frame)
        self.shoulder_id = self.model.getFrameId("shoulder_link")
        self.wrist_id = self.model.getFrameId("wrist_3_link")  # DH frame 5's origin

    def tool_base(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool positions (M, 3) and rotations (M, 3, 3) in the base frame."""
        p = np.empty((q_rad.shape[0], 3))
        R = np.empty((q_rad.shape[0], 3, 3))
        for j, q in enumerate(q_rad):
            M = pin.updateFramePlacement(self.model, self._fk(q), self.tool_id)
            p[j], R[j] = M.translation, M.rotation
        return p, R

    def _fk(self, q: np.ndarray) -> pin.Data:
        pin.forwardKinematics(self.model, self.data, q)
        return self.data

    def shoulder_distance_m(self, q_rad: np.ndarray) -> np.ndarray:
        """(M,) distance of the wrist point from the shoulder's singular plane (docstring)."""
        out = np.empty(q_rad.shape[0])
        for j, q in enumerate(q_rad):
            pin.framesForwardKinematics(self.model, self.data, q)
            sh, wr = self.data.oMf[self.shoulder_id], self.data.oMf[self.wrist_id]
            out[j] = abs(float(sh.rotation[:, 0] @ (wr.translation - sh.translation)))
        return out

    def manipulability(self, q_rad: np.ndarray) -> np.ndarray:
        """(M,) |det J| of the 6 x 6 tool Jacobian."""
        out = np.empty(q_rad.shape[0])
        for j, q in enumerate(q_rad):
            J = pin.computeFrameJacobian(self.model, self.data, q, self.tool_id,
                                         pin.LOCAL_WORLD_ALIGNED)
            out[j] = abs(float(np.linalg.det(J)))
        return out


@cache
def tool_kinematics(robot: str) -> ToolKinematics:
    """One :class:`ToolKinematics` per robot and process."""
    return ToolKinematics(robot)


def to_world(p_base: np.ndarray, R_base: np.ndarray, base_pose_world: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of base-frame ones on bases (x, y, phi), rowwise."""
    c, s = np.cos(base_pose_world[:, 2]), np.sin(base_pose_world[:, 2])
    Rz = np.zeros((c.size, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    p = np.einsum("kij,kj->ki", Rz, p_base)
    p[:, :2] += base_pose_world[:, :2]
    return p, np.einsum("kij,kjl->kil", Rz, R_base)


# ---- measurements -----------------------------------------------------------------------------
@dataclass
class TrackingErrors:
    """Tool errors against the request's interpolant: dense maxima and at the samples.

    ``*_between_*``: over the dense grid (samples included); ``*_at_samples_*``: at the
    request's time stamps. Metres and degrees; ``t_*`` the instants of the maxima (s).
    """

    position_error_between_max_m: float
    t_position_error_between_max_s: float
    orientation_error_between_max_deg: float
    t_orientation_error_between_max_deg_s: float
    position_error_at_samples_max_m: float
    orientation_error_at_samples_max_deg: float


def orientation_errors_deg(R_des: np.ndarray, R: np.ndarray, mode: str) -> np.ndarray:
    """(M,) angles between desired and actual rotations: whole rotation or tool z axis."""
    if mode == "free":
        return np.zeros(R.shape[0])
    if mode == "tool_axis":
        c = np.einsum("ki,ki->k", R_des[:, :, 2], R[:, :, 2])
    else:
        c = (np.einsum("kij,kij->k", R_des, R) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def tool_errors(ref: Reference, t_s: np.ndarray, p_world: np.ndarray, R_world: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and orientation (deg) errors (M,) of tool poses against the interpolant."""
    e_p = np.linalg.norm(p_world - ref.positions_at(t_s), axis=1)
    if ref.rotations_world is None:
        return e_p, np.zeros_like(e_p)
    return e_p, orientation_errors_deg(ref.rotations_at(t_s), R_world, ref.mode)


def tracking_errors(ref: Reference, t_s: np.ndarray, p_world: np.ndarray, R_world: np.ndarray
                    ) -> TrackingErrors:
    """:class:`TrackingErrors` of tool poses at ``t_s`` (which must hold the request's stamps
    inside it; :func:`evaluation_times` makes such a grid)."""
    e_p, e_o = tool_errors(ref, t_s, p_world, R_world)
    inside = (t_s >= ref.t_s[0] - 1e-12) & (t_s <= ref.t_s[-1] + 1e-12)
    at = np.isin(np.round(t_s, 9), np.round(ref.t_s, 9)) & inside
    ip = int(np.argmax(np.where(inside, e_p, -1.0)))
    io = int(np.argmax(np.where(inside, e_o, -1.0)))
    return TrackingErrors(
        position_error_between_max_m=float(e_p[ip]), t_position_error_between_max_s=float(t_s[ip]),
        orientation_error_between_max_deg=float(e_o[io]),
        t_orientation_error_between_max_deg_s=float(t_s[io]),
        position_error_at_samples_max_m=float(e_p[at].max()) if at.any() else math.nan,
        orientation_error_at_samples_max_deg=float(e_o[at].max()) if at.any() else math.nan)


def evaluation_times(motion: PlanMotion, ref: Reference, rate_hz: float = ARM_RATE_HZ
                     ) -> np.ndarray:
    """The dense grid over the plan's and the request's common span, plus the request's stamps."""
    t0 = max(float(motion.t_s[0]), float(ref.t_s[0]))
    t1 = min(float(motion.t_s[-1]), float(ref.t_s[-1]))
    stamps = ref.t_s[(ref.t_s >= t0) & (ref.t_s <= t1)]
    return np.union1d(dense_times(t0, t1, rate_hz), stamps)


@dataclass
class Singularities:
    """Singularity margins along a joint motion: minima and when (module docstring)."""

    wrist_abs_sin_q5_min: float
    t_wrist_min_s: float
    elbow_abs_sin_q3_min: float
    t_elbow_min_s: float
    shoulder_distance_min_m: float
    t_shoulder_min_s: float
    manipulability_min: float
    t_manipulability_min_s: float
    samples_wrist_below: int  # plan samples with |sin q5| below ``threshold``
    samples_elbow_below: int
    threshold: float


def singularity_margins(robot: str, t_s: np.ndarray, q_rad: np.ndarray,
                        q_samples_rad: np.ndarray, threshold: float = 0.1) -> Singularities:
    """Margins of the motion ``q_rad`` at ``t_s``; sample counts from ``q_samples_rad``."""
    kin = tool_kinematics(robot)
    wrist = np.abs(np.sin(q_rad[:, WRIST]))
    elbow = np.abs(np.sin(q_rad[:, ELBOW]))
    shoulder = kin.shoulder_distance_m(q_rad)
    manip = kin.manipulability(q_rad)
    return Singularities(
        wrist_abs_sin_q5_min=float(wrist.min()), t_wrist_min_s=float(t_s[np.argmin(wrist)]),
        elbow_abs_sin_q3_min=float(elbow.min()), t_elbow_min_s=float(t_s[np.argmin(elbow)]),
        shoulder_distance_min_m=float(shoulder.min()),
        t_shoulder_min_s=float(t_s[np.argmin(shoulder)]),
        manipulability_min=float(manip.min()), t_manipulability_min_s=float(t_s[np.argmin(manip)]),
        samples_wrist_below=int(np.sum(np.abs(np.sin(q_samples_rad[:, WRIST])) < threshold)),
        samples_elbow_below=int(np.sum(np.abs(np.sin(q_samples_rad[:, ELBOW])) < threshold)),
        threshold=threshold)


def acceleration_sign_flip_run(qdd_rad_s2: np.ndarray, floor_rad_s2: float = 0.1) -> int:
    """Longest run of successive intervals whose held acceleration flips sign (any joint),
    counting only accelerations above ``floor_rad_s2`` in magnitude: chattering."""
    a = qdd_rad_s2[:-1]
    flips = (a[1:] * a[:-1] < 0) & (np.abs(a[1:]) > floor_rad_s2) & (np.abs(a[:-1]) > floor_rad_s2)
    best = 0
    for col in flips.T:
        run = 0
        for f in col:
            run = run + 1 if f else 0
            best = max(best, run)
    return best


@dataclass
class ControllerReplay:
    """Everything :func:`replay_controllers` measures (SI units; see the field comments)."""

    points_rule: str  # the JTC's rule for the answer's points: linear, cubic or quintic
    plan_vs_controller_max_rad: float  # |q_controller - q_plan| max over joints and time
    plan_vs_cubic_max_rad: float
    plan_vs_quintic_max_rad: float
    plan_vs_quintic_tool_max_m: float  # the same at the tool (on the plan's own base)
    t_plan_vs_quintic_max_s: float
    tracking_plan_own: TrackingErrors  # the plan's own continuous motion, exact base arcs
    tracking_controller_exact_base: TrackingErrors  # JTC joints, base on the exact arcs
    tracking_controller: TrackingErrors  # JTC joints, base ticked at 50 Hz
    # The MiR-ramped base driven by what the answer sends the driver: the command stream
    # (ros.base_commands) when it has one, else the plan's rows (``base_commands_source``).
    base_commands_source: str
    tracking_controller_ramped_base: TrackingErrors  # JTC joints, MiR-ramped base
    tracking_controller_ramped_plan_commands: TrackingErrors  # ... the base on the plan's rows
    base_command_step_max_m_s: float  # between the plan's rows
    base_command_step_max_rad_s: float
    base_command_accel_max_m_s2: float  # sent commands: largest change per 50 Hz tick x rate
    base_command_accel_max_rad_s2: float
    base_lag_ticked_max_m: float  # base position vs the plan's exact arcs (plan's rows)
    base_lag_ramped_max_m: float  # ramped base starting at the first command
    base_lag_ramped_from_rest_max_m: float  # ramped base starting at rest
    base_heading_lag_ramped_max_rad: float
    base_tool_offset_ramped_max_m: float  # the plan's joints on the ramped vs the exact base
    base_lag_ramped_plan_commands_max_m: float  # the same three on the plan's rows
    base_heading_lag_ramped_plan_commands_max_rad: float
    base_tool_offset_ramped_plan_commands_max_m: float
    singularities: Singularities
    acceleration_sign_flip_run_max: int
    first_point_at_rest: bool
    last_point_at_rest: bool
    last_point_speed_max_rad_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        return asdict(self)


def points_rule(motion: PlanMotion) -> str:
    """Which interpolation the JTC applies to the answer's points."""
    if motion.ros_qd_rad_s is None:
        return "linear"
    return "cubic" if motion.ros_qdd_rad_s2 is None else "quintic"


def _tool_world(robot: str, q_rad: np.ndarray, base_pose_world: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    p, R = tool_kinematics(robot).tool_base(q_rad)
    return to_world(p, R, base_pose_world)


def _replay_bases(motion: PlanMotion, t_s: np.ndarray, sent: str) -> dict[str, BaseReplay]:
    """The base replays the measures compare: the plan's arcs, its rows ticked and ramped, and
    the sent commands (``sent``: plan or stream) ramped from the first command and from rest."""
    bases = {name: replay_base(motion, t_s, ctrl) for name, ctrl in
             (("exact", EXACT_BASE), ("ticked", TICKED_BASE), ("ramped_plan", MIR_RAMPED_BASE))}
    bases["ramped"] = replay_base(motion, t_s, MIR_RAMPED_BASE, source=sent)
    bases["from_rest"] = replay_base(motion, t_s, MIR_RAMPED_BASE, from_rest=True, source=sent)
    return bases


def _base_errors(bases: dict[str, BaseReplay], p_plan_b: np.ndarray, R_plan_b: np.ndarray
                 ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, float]]:
    """Against the plan's arcs: base position errors (m, per instant), heading error maxima
    (rad) and the tool's displacement maxima (m; the plan's joints carried by each base)."""
    exact = bases["exact"].pose_world
    lag = {n: np.linalg.norm(bases[n].pose_world[:, :2] - exact[:, :2], axis=1)
           for n in ("ticked", "ramped", "from_rest", "ramped_plan")}
    heading = {n: float(np.abs(bases[n].pose_world[:, 2] - exact[:, 2]).max())
               for n in ("ramped", "ramped_plan")}
    p_exact_w = to_world(p_plan_b, R_plan_b, exact)[0]
    offset = {n: float(np.linalg.norm(to_world(p_plan_b, R_plan_b, bases[n].pose_world)[0]
                                      - p_exact_w, axis=1).max())
              for n in ("ramped", "ramped_plan")}
    return lag, heading, offset


def replay_controllers(motion: PlanMotion, ref: Reference, rate_hz: float = ARM_RATE_HZ
                       ) -> ControllerReplay:
    """Replay ``motion`` through the arm's and the base's controllers and measure it."""
    t = evaluation_times(motion, ref, rate_hz)
    q_plan, _, _ = plan_own_sample(motion, t)
    q_ctrl, _, _ = controller_sample(motion, t, "auto")
    q_cubic, _, _ = controller_sample(motion, t, "cubic")
    q_quint, _, _ = controller_sample(motion, t, "quintic")
    sent = "stream" if motion.stream_t_s is not None else "plan"
    bases = _replay_bases(motion, t, sent)
    kin = tool_kinematics(motion.robot)
    p_plan_b, R_plan_b = kin.tool_base(q_plan)
    p_ctrl_b, R_ctrl_b = kin.tool_base(q_ctrl)
    p_quint_b, _ = kin.tool_base(q_quint)
    d_tool = np.linalg.norm(p_quint_b - p_plan_b, axis=1)  # a rigid base moves both alike

    def track(p_b: np.ndarray, R_b: np.ndarray, base: str) -> TrackingErrors:
        return tracking_errors(ref, t, *to_world(p_b, R_b, bases[base].pose_world))

    lag, heading, offset = _base_errors(bases, p_plan_b, R_plan_b)
    steps = np.abs(np.diff(motion.base_cmd_world[:-1], axis=0)) if motion.t_s.size > 2 else (
        np.zeros((1, 2)))
    sent_cmd = base_commands(motion, sent)[1]
    sent_steps = (np.abs(np.diff(sent_cmd, axis=0)).max(axis=0) if sent_cmd.shape[0] > 1
                  else np.zeros(2))
    last_speed = (float(np.abs(motion.ros_qd_rad_s[-1]).max())
                  if motion.ros_qd_rad_s is not None else 0.0)
    first_speed = (float(np.abs(motion.ros_qd_rad_s[0]).max())
                   if motion.ros_qd_rad_s is not None else 0.0)
    return ControllerReplay(
        points_rule=points_rule(motion),
        plan_vs_controller_max_rad=float(np.abs(q_ctrl - q_plan).max()),
        plan_vs_cubic_max_rad=float(np.abs(q_cubic - q_plan).max()),
        plan_vs_quintic_max_rad=float(np.abs(q_quint - q_plan).max()),
        plan_vs_quintic_tool_max_m=float(d_tool.max()),
        t_plan_vs_quintic_max_s=float(t[np.argmax(d_tool)]),
        tracking_plan_own=track(p_plan_b, R_plan_b, "exact"),
        tracking_controller_exact_base=track(p_ctrl_b, R_ctrl_b, "exact"),
        tracking_controller=track(p_ctrl_b, R_ctrl_b, "ticked"),
        base_commands_source=sent,
        tracking_controller_ramped_base=track(p_ctrl_b, R_ctrl_b, "ramped"),
        tracking_controller_ramped_plan_commands=track(p_ctrl_b, R_ctrl_b, "ramped_plan"),
        base_command_step_max_m_s=float(steps[:, 0].max()),
        base_command_step_max_rad_s=float(steps[:, 1].max()),
        base_command_accel_max_m_s2=float(sent_steps[0] * BASE_RATE_HZ),
        base_command_accel_max_rad_s2=float(sent_steps[1] * BASE_RATE_HZ),
        base_lag_ticked_max_m=float(lag["ticked"].max()),
        base_lag_ramped_max_m=float(lag["ramped"].max()),
        base_lag_ramped_from_rest_max_m=float(lag["from_rest"].max()),
        base_heading_lag_ramped_max_rad=heading["ramped"],
        base_tool_offset_ramped_max_m=offset["ramped"],
        base_lag_ramped_plan_commands_max_m=float(lag["ramped_plan"].max()),
        base_heading_lag_ramped_plan_commands_max_rad=heading["ramped_plan"],
        base_tool_offset_ramped_plan_commands_max_m=offset["ramped_plan"],
        singularities=singularity_margins(motion.robot, t, q_plan, motion.q_rad),
        acceleration_sign_flip_run_max=acceleration_sign_flip_run(motion.qdd_rad_s2),
        first_point_at_rest=first_speed <= JTC_REST_SPEED_RAD_S,
        last_point_at_rest=last_speed <= JTC_REST_SPEED_RAD_S,
        last_point_speed_max_rad_s=last_speed)
