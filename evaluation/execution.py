"""Replay a plan the way the robot would execute it, and measure the end-effector error.

This is mmplan's counterpart of the seed's "simulation" columns (its Tables 5.1-5.3), without
Gazebo: the two controllers the seed's ROS node talks to are modelled directly.

Base
    The ``base_cmd`` rows [v, omega] are published at the plan's time stamps and held (zero-order
    hold). A base controller running at ``base_rate_hz`` (>= 50 Hz) samples the command in force
    at each of its ticks and holds it for the tick; the base then moves along the exact unicycle
    arc for that constant (v, omega). An optional first-order velocity lag (time constant
    ``base_lag_s``) makes the wheel velocities follow the command as ``dv/dt = (v_cmd - v) / tau``
    (discretised exactly per simulation step of 1 / ``controller_rate_hz``); zero means ideal.

Arm
    The joint waypoints are one trajectory for a ros2_control JointTrajectoryController,
    sampled at the controller rate (500 Hz): with positions, velocities and accelerations it
    interpolates each segment with the quintic polynomial that matches all three at both ends;
    with positions and velocities only (what mmplan's answer sends) with the cubic that matches
    those. The joints are assumed to follow the sampled set points exactly (ideal position
    control).

Error
    Forward kinematics (Pinocchio) of the replayed joints on the replayed base, against the
    desired path at the same instants: either the dense reference the caller gives (for the
    seed's analytic paths) or the problem's samples interpolated in time by a cubic spline
    (periodic for closed paths).

Which acceleration a waypoint carries depends on the planner: mmplan's ``qddot`` rows are held
constant over each interval (a jump at every waypoint), so its answer sends none and the cubic
reproduces its motion exactly (``accel="none"``); ``accel="zoh"`` gives each waypoint the mean
of the two neighbouring intervals' (a quintic that strays from that motion); the baselines give
the acceleration at the waypoint itself (``accel="point"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from evaluation.controller import jtc_sample
from robots.frames import unicycle_step
from solver.problem import OrientationMode, PlanningProblem, rotation_angle_deg
from solver.result import PlanResult

ARM_RATE_HZ = 500.0
BASE_RATE_HZ = 50.0


# ---- arm: the JointTrajectoryController's quintic segments ------------------------------------
def quintic_coefficients(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray,
                         v1: np.ndarray, a1: np.ndarray, T: float) -> np.ndarray:
    """Coefficients c0..c5 (axis 0) of the quintic through two (pos, vel, acc) end points.

    ``p(s) = sum_i c_i s^i`` for ``0 <= s <= T``; every argument is an array of joints.
    """
    p0, v0, a0, p1, v1, a1 = (np.asarray(a, dtype=float) for a in (p0, v0, a0, p1, v1, a1))
    dp = p1 - p0
    T2, T3 = T * T, T * T * T
    c3 = (20 * dp - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3)
    c4 = (-30 * dp + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T3 * T)
    c5 = (12 * dp - 6 * (v1 + v0) * T - (a0 - a1) * T2) / (2 * T3 * T2)
    return np.stack([p0, v0, 0.5 * a0, c3, c4, c5])


def sample_quintic_trajectory(t_s: np.ndarray, q: np.ndarray, qdot: np.ndarray,
                              qddot: np.ndarray, times: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration set points at ``times`` of the quintic spline.

    ``q``, ``qdot``, ``qddot``: (N+1, n) waypoint values at ``t_s``. Before the first waypoint
    the first is held, after the last the last is held at rest, as the controller does.
    """
    t_s = np.asarray(t_s, dtype=float)
    q, qdot, qddot = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, qdot, qddot))
    if q.shape[0] == 1 and t_s.size > 1:
        q, qdot, qddot = q.T, qdot.T, qddot.T
    times = np.asarray(times, dtype=float)
    n = q.shape[1]
    pos = np.empty((times.size, n))
    vel = np.empty_like(pos)
    acc = np.empty_like(pos)
    seg = np.clip(np.searchsorted(t_s, times, side="right") - 1, 0, t_s.size - 2)
    for k in np.unique(seg):
        T = float(t_s[k + 1] - t_s[k])
        c = quintic_coefficients(q[k], qdot[k], qddot[k], q[k + 1], qdot[k + 1], qddot[k + 1], T)
        idx = np.nonzero(seg == k)[0]
        s = np.clip(times[idx] - t_s[k], 0.0, T)[:, None]
        pos[idx] = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
        vel[idx] = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
        acc[idx] = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))
    before, after = times < t_s[0], times > t_s[-1]
    pos[before], vel[before], acc[before] = q[0], qdot[0], qddot[0]
    pos[after], vel[after], acc[after] = q[-1], 0.0, 0.0
    return pos, vel, acc


def waypoint_accelerations(qddot: np.ndarray, accel: str) -> np.ndarray:
    """The acceleration each waypoint carries to the quintic (see the module docstring)."""
    a = np.asarray(qddot, dtype=float)
    if accel == "point":
        return a.copy()
    if accel != "zoh":
        raise ValueError(f"accel must be 'zoh' or 'point', got {accel!r}")
    out = a.copy()
    if a.shape[0] >= 3:
        out[1:-1] = 0.5 * (a[:-2] + a[1:-1])
        out[-1] = a[-2]
    return out


# ---- base: zero-order-held unicycle commands --------------------------------------------------
def integrate_base(t_s: np.ndarray, base_cmd: np.ndarray, pose0: np.ndarray,
                   times: np.ndarray, base_rate_hz: float = BASE_RATE_HZ,
                   lag_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Base poses and applied (v, omega) at ``times`` (a uniform grid from ``t_s[0]``).

    The command row in force at each base-controller tick (every ``1 / base_rate_hz`` from
    ``t_s[0]``) is held until the next tick; ``times`` must step by a whole fraction of that.
    """
    t_s = np.asarray(t_s, dtype=float)
    cmd = np.asarray(base_cmd, dtype=float)
    times = np.asarray(times, dtype=float)
    if times.size < 2:
        return np.asarray(pose0, dtype=float)[None].copy(), cmd[:1].copy()
    dt = float(times[1] - times[0])
    ratio = (1.0 / base_rate_hz) / dt
    sub = int(round(ratio))
    if base_rate_hz < 50.0 - 1e-9:
        raise ValueError("the base controller rate must be at least 50 Hz")
    if sub < 1 or abs(ratio - sub) > 1e-6:
        raise ValueError("the simulation step must divide the base controller period")
    poses = np.empty((times.size, 3))
    applied = np.empty((times.size, 2))
    pose = np.asarray(pose0, dtype=float).copy()
    vel = np.zeros(2) if lag_s > 0 else None
    held = cmd[0]
    alpha = 1.0 - math.exp(-dt / lag_s) if lag_s > 0 else 1.0
    for j, tau in enumerate(times):
        poses[j] = pose
        if j % sub == 0:  # a base-controller tick: read the command in force now
            k = int(np.searchsorted(t_s, tau + 1e-9, side="right") - 1)
            held = cmd[min(max(k, 0), cmd.shape[0] - 1)]
        if vel is None:
            u = held
        else:
            v_start = vel.copy()
            vel = vel + alpha * (held - vel)
            u = 0.5 * (v_start + vel)
        applied[j] = u
        pose = unicycle_step(pose, float(u[0]), float(u[1]), dt)
    return poses, applied


# ---- the replay -------------------------------------------------------------------------------
@dataclass
class Execution:
    """A replayed plan at controller rate and its end-effector error against the desired path."""

    t_s: np.ndarray  # (M,) controller instants
    q_rad: np.ndarray  # (M, n) joint set points
    base_pose_world: np.ndarray  # (M, 3)
    ee_position_world_m: np.ndarray  # (M, 3)
    desired_position_world_m: np.ndarray  # (M, 3)
    error_m: np.ndarray  # (M, 3) executed minus desired, per axis
    orientation_error_deg: np.ndarray  # (M,)
    mean_m: list[float]  # per axis x, y, z: mean |e|
    max_m: list[float]
    rmse_m: list[float]
    norm_max_m: float
    orientation_error_max_deg: float

    def summary(self) -> dict[str, object]:
        return {"mean_m": self.mean_m, "max_m": self.max_m, "rmse_m": self.rmse_m,
                "norm_max_m": self.norm_max_m,
                "orientation_error_max_deg": self.orientation_error_max_deg}


def _desired_positions(problem: PlanningProblem, times: np.ndarray) -> np.ndarray:
    t, p = problem.t_s, problem.positions_world_m
    closed = bool(np.allclose(p[0], p[-1], atol=1e-9))
    spline = CubicSpline(t, p, axis=0, bc_type="periodic" if closed else "not-a-knot")
    return spline(np.clip(times, t[0], t[-1]))


def _desired_rotations(problem: PlanningProblem, times: np.ndarray) -> np.ndarray:
    R = problem.target_rotations()
    slerp = Slerp(problem.t_s, Rotation.from_matrix(R))
    return slerp(np.clip(times, problem.t_s[0], problem.t_s[-1])).as_matrix()


def replay(problem: PlanningProblem, t_s: np.ndarray, q: np.ndarray, qdot: np.ndarray,
           qddot: np.ndarray, base_pose: np.ndarray, base_cmd: np.ndarray, *,
           accel: str = "none", arm_rate_hz: float = ARM_RATE_HZ,
           base_rate_hz: float = BASE_RATE_HZ, base_lag_s: float = 0.0,
           reference_positions: np.ndarray | None = None) -> Execution:
    """Execute the waypoints at controller rate and measure the error (module docstring).

    ``reference_positions``: the desired path at the controller instants
    ``t_s[0] + j / arm_rate_hz`` (j = 0 .. M-1, M = floor(duration * rate) + 1), if known
    exactly; otherwise the problem's samples are interpolated.
    """
    t_s = np.asarray(t_s, dtype=float)
    duration = float(t_s[-1] - t_s[0])
    m = int(math.floor(duration * arm_rate_hz + 1e-6)) + 1
    times = t_s[0] + np.arange(m) / arm_rate_hz
    if accel == "none":  # positions and velocities: the controller's cubic
        q_sp, _, _ = jtc_sample(t_s, np.asarray(q, dtype=float), np.asarray(qdot, dtype=float),
                                None, times)
    else:
        q_sp, _, _ = sample_quintic_trajectory(t_s, q, qdot,
                                               waypoint_accelerations(qddot, accel), times)
    poses, _ = integrate_base(t_s, base_cmd, np.asarray(base_pose)[0], times,
                              base_rate_hz=base_rate_hz, lag_s=base_lag_s)
    kin = problem.robot
    ee = np.empty((m, 3))
    rot = np.empty((m, 3, 3))
    for j in range(m):
        ee[j], rot[j] = kin.ee_world(q_sp[j], poses[j])
    if reference_positions is not None:
        desired = np.asarray(reference_positions, dtype=float)
        if desired.shape != (m, 3):
            raise ValueError(f"reference_positions must be ({m}, 3), got {desired.shape}")
    else:
        desired = _desired_positions(problem, times)
    err = ee - desired
    mode = problem.orientation or OrientationMode.FREE
    if mode is OrientationMode.FREE:
        ang = np.zeros(m)
    else:
        R_des = _desired_rotations(problem, times)
        ang = np.array([rotation_angle_deg(R_des[j], rot[j], mode) for j in range(m)])
    abs_err = np.abs(err)
    return Execution(
        t_s=times, q_rad=q_sp, base_pose_world=poses, ee_position_world_m=ee,
        desired_position_world_m=desired, error_m=err, orientation_error_deg=ang,
        mean_m=abs_err.mean(axis=0).tolist(), max_m=abs_err.max(axis=0).tolist(),
        rmse_m=np.sqrt((err ** 2).mean(axis=0)).tolist(),
        norm_max_m=float(np.linalg.norm(err, axis=1).max()),
        orientation_error_max_deg=float(ang.max()))


def replay_result(problem: PlanningProblem, result: PlanResult, *, accel: str = "none",
                  **kwargs: object) -> Execution:
    """:func:`replay` of a :class:`PlanResult` (mmplan's as its answer sends it:
    ``accel="none"``; the baselines': "point")."""
    if not result.has_trajectory:
        raise ValueError("the result has no trajectory to execute")
    return replay(problem, result.t_s, result.q_rad, result.qdot_rad_s, result.qddot_rad_s2,
                  result.base_pose_world, result.base_cmd, accel=accel, **kwargs)  # type: ignore[arg-type]
