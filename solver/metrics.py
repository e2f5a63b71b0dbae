"""Quality metrics and constraint checks of a plan, recomputed from its trajectories (not
from the NLP): the robot's kinematics written out symbolically (Pinocchio's, as CasADi
functions) and evaluated at all states at once (:class:`Batched`, compiled when a compiler is
at hand).

Inputs are the returned trajectories, so the same functions judge mmplan's plans and the
baselines'. Frames: world; units: SI (errors in metres and degrees).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from robots.frames import integrate_unicycle, quat_xyzw_to_matrix, wrap_angle
from robots.model import RobotModel
from solver.compiled import StageCompiler, default_compiler
from solver.problem import OrientationMode, PlanningProblem
from solver.result import Diagnostic, Metrics


def ee_poses_world(kin: RobotModel, q_rad: np.ndarray, base_pose_world: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """End-effector positions (N+1, 3) and rotations (N+1, 3, 3) in the world, the arm's FK
    (the robot's CasADi ``fk_base``, Pinocchio's kinematics written out) at every state at
    once: a Python loop over Pinocchio cost ~12 us a state, 0.15 s at 12000 samples."""
    return _ee_world_batch(kin, np.asarray(q_rad, dtype=float),
                           np.asarray(base_pose_world, dtype=float))


def manipulabilities(kin: RobotModel, q_rad: np.ndarray) -> np.ndarray:
    """Yoshikawa's measure sqrt(det(J J^T)) of the arm Jacobian at each row of ``q_rad``
    (K, n): :meth:`RobotModel.manipulability` for many postures, from the symbolic FK's
    Jacobian mapped over them (Pinocchio one posture at a time: ~15 us each)."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape[0] == 0:
        return np.zeros(0)
    J = _batched(_arm_jacobian_function(kin))(q)[0]  # (K, 6, n)
    return np.sqrt(np.maximum(np.linalg.det(J @ J.transpose(0, 2, 1)), 0.0))


def shoulder_distances_m(kin: RobotModel, q_rad: np.ndarray) -> np.ndarray:
    """The shoulder singularity measure (m, signed; :meth:`RobotModel.shoulder_distance_sx`)
    at each row of ``q_rad`` (K, n), mapped over them."""
    q = np.asarray(q_rad, dtype=float)
    if q.shape[0] == 0:
        return np.zeros(0)
    return _batched(_shoulder_function(kin))(q)[0][:, 0]


@functools.lru_cache(maxsize=8)
def _shoulder_function(kin: RobotModel) -> ca.Function:
    q = ca.SX.sym("q", kin.n_joints)
    return ca.Function("shoulder_distance", [q], [kin.shoulder_distance_sx(q)])


@functools.lru_cache(maxsize=8)
def _arm_jacobian_function(kin: RobotModel) -> ca.Function:
    """q -> the 6 x n end-effector Jacobian in the base frame's axes: linear velocity rows of
    the FK's position, angular velocity rows vee(dR/dq_i R^T) (Pinocchio's
    LOCAL_WORLD_ALIGNED Jacobian)."""
    q = ca.SX.sym("q", kin.n_joints)
    p, R = kin.fk_base(q)
    cols = []
    for i in range(kin.n_joints):
        W = ca.reshape(ca.jacobian(R, q[i]), 3, 3) @ R.T  # skew: joint i's angular velocity
        cols.append(ca.vertcat(W[2, 1], W[0, 2], W[1, 0]))
    return ca.Function("arm_jacobian", [q], [ca.vertcat(ca.jacobian(p, q), ca.horzcat(*cols))])


class Batched:
    """An SX function of column vectors evaluated at many points at once: mapped over
    ``chunk`` points at a time (the inputs ``shared`` are the same for every point), machine
    code once the compiler has it (the process's unless given; the virtual machine until
    then), through CasADi's buffers. A (K, n) array in row-major order is the (n, K) matrix a
    map takes in column-major order, so the points go in and out without a DM (whose
    conversions cost as much as the evaluation: 1.2 ms for 800 states' clearance rows). One
    map of a fixed size, the last chunk padded: a map per point count cost ~4 us a point to
    build, every new sample count's answer. The numbers are the function's to rounding.

    Not reentrant: one buffer per instance, filled and evaluated in separate steps, so one
    thread at a time (a service worker plans one request at a time). Its compiler is the
    process's (``solver.compiled.default_compiler``, ``$MMPLAN_COMPILE``) unless given: a
    ``Planner(compiler=...)`` does not reach the clearance and metrics' instances."""

    def __init__(self, f: ca.Function, shared: tuple[int, ...] = (),
                 compiler: StageCompiler | None = None, chunk: int = 128) -> None:
        x = f.sx_in()
        # Dense outputs: each point's output is then its (rows * cols) values, column-major.
        self._f = ca.Function(f.name(), x, [ca.densify(y) for y in f.call(x)])
        self._shapes = [f.size_out(i) for i in range(f.n_out())]
        self._shared = shared
        self._compiler = compiler
        self._compiled = False
        self._digest: str | None = None
        self.chunk = chunk
        self._map: tuple[ca.Function, Any, Callable[[], None]] | None = None

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """The outputs (K, rows) or (K, rows, cols) at the K points of the mapped inputs
        (K, n_i) (shared ones: (n_i,))."""
        ins = [np.ascontiguousarray(a, dtype=float) for a in args]
        mapped = [i for i in range(len(ins)) if i not in self._shared]
        K = ins[mapped[0]].shape[0]
        outs = [np.empty((K, c, r)) for r, c in self._shapes]
        if K:
            _, buffer, evaluate = self._mapped()
            for i in self._shared:
                buffer.set_arg(i, memoryview(ins[i]))
            for a in range(0, K, self.chunk):
                self._evaluate(buffer, evaluate, [ins[i][a:a + self.chunk] for i in mapped],
                               [y[a:a + self.chunk] for y in outs], mapped)
        return [y[:, 0, :] if y.shape[1] == 1 else y.transpose(0, 2, 1) for y in outs]

    def _evaluate(self, buffer: Any, evaluate: Callable[[], None], ins: list[np.ndarray],
                  outs: list[np.ndarray], mapped: list[int]) -> None:
        """One chunk: its mapped inputs and outputs (m, ...), m <= chunk (then padded)."""
        m = ins[0].shape[0]
        if m < self.chunk:  # the last one: padded with zeros, its outputs copied out
            padded = [np.zeros((self.chunk, *x.shape[1:])) for x in ins]
            for x, p in zip(ins, padded, strict=True):
                p[:m] = x
            res = [np.empty((self.chunk, *y.shape[1:])) for y in outs]
            self._evaluate(buffer, evaluate, padded, res, mapped)
            for y, r in zip(outs, res, strict=True):
                y[:] = r[:m]
            return
        for i, x in zip(mapped, ins, strict=True):
            buffer.set_arg(i, memoryview(x))
        for i, y in enumerate(outs):
            buffer.set_res(i, memoryview(y))
        evaluate()

    def _mapped(self) -> tuple[ca.Function, Any, Callable[[], None]]:
        if not self._compiled:
            compiler = self._compiler or default_compiler()
            if compiler.enabled:
                self._digest = self._digest or compiler.digest(self._f)
                compiled = compiler.function(self._f, self._digest)
                if compiled is not self._f:  # from now on: the machine code's map
                    self._f, self._compiled, self._map = compiled, True, None
        if self._map is None:
            f = self._f.map(f"{self._f.name()}_map", "serial", self.chunk,
                            list(self._shared), [])
            self._map = (f, *f.buffer())
        return self._map


@functools.lru_cache(maxsize=16)
def _batched(f: ca.Function) -> Batched:
    """One :class:`Batched` per function and process."""
    return Batched(f)


def orientation_errors_deg(R_des: np.ndarray, R: np.ndarray, mode: OrientationMode
                           ) -> np.ndarray:
    """Per-sample orientation error: rotation angle (full) or tool-axis angle (tool_axis)."""
    if mode is OrientationMode.FREE:
        return np.zeros(R.shape[0])
    if mode is OrientationMode.TOOL_AXIS:
        c = np.einsum("ki,ki->k", R_des[:, :, 2], R[:, :, 2])
    else:
        c = (np.einsum("kij,kij->k", R_des, R) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def compute_metrics(problem: PlanningProblem, q_rad: np.ndarray, qdot_rad_s: np.ndarray,
                    qddot_rad_s2: np.ndarray, base_pose_world: np.ndarray,
                    ee_position_world_m: np.ndarray | None = None,
                    ee_rotation_world: np.ndarray | None = None) -> Metrics:
    """Metrics of a plan on ``problem``'s time stamps (``qddot`` row k held on [t_k, t_k+1))."""
    assert problem.orientation is not None and problem.limits is not None
    kin = problem.robot
    t = problem.t_s
    h = np.diff(t)
    if ee_position_world_m is None or ee_rotation_world is None:
        ee_position_world_m, ee_rotation_world = ee_poses_world(problem.robot, q_rad,
                                                                base_pose_world)
    # Tracking errors over the samples the end effector follows (not a run-up or run-out).
    tracked = problem.tracked_mask
    e = (ee_position_world_m - problem.positions_world_m)[tracked]
    ori = orientation_errors_deg(problem.target_rotations(), ee_rotation_world,
                                 problem.orientation)[tracked]
    manip = manipulabilities(kin, q_rad)
    dxy = np.diff(base_pose_world[:, :2], axis=0)
    phim = 0.5 * (base_pose_world[:-1, 2] + base_pose_world[1:, 2])
    lateral = (-dxy[:, 0] * np.sin(phim) + dxy[:, 1] * np.cos(phim)) / h
    lo, hi = np.asarray(problem.limits.q_min_rad), np.asarray(problem.limits.q_max_rad)
    violation = float(max(0.0, np.max(q_rad - hi), np.max(lo - q_rad)))
    cyc = None
    if problem.cyclic:
        d_pose = base_pose_world[-1] - base_pose_world[0]
        d_pose[2] = float(wrap_angle(d_pose[2]))
        cyc = float(max(np.max(np.abs(q_rad[-1] - q_rad[0])),
                        np.max(np.abs(qdot_rad_s[-1] - qdot_rad_s[0])),
                        np.max(np.abs(d_pose))))
    return Metrics(
        position_error_mean_m=np.mean(np.abs(e), axis=0).tolist(),
        position_error_max_m=np.max(np.abs(e), axis=0).tolist(),
        position_error_rmse_m=np.sqrt(np.mean(e * e, axis=0)).tolist(),
        position_error_norm_max_m=float(np.max(np.linalg.norm(e, axis=1))),
        orientation_error_mean_deg=float(np.mean(ori)),
        orientation_error_max_deg=float(np.max(ori)),
        smoothness=float(np.sum(np.sum(qddot_rad_s2[:-1] ** 2, axis=1) * h)),
        peak_qdot_rad_s=np.max(np.abs(qdot_rad_s), axis=0).tolist(),
        peak_qddot_rad_s2=np.max(np.abs(qddot_rad_s2), axis=0).tolist(),
        base_path_length_m=float(np.sum(np.linalg.norm(dxy, axis=1))),
        base_rotation_rad=float(np.sum(np.abs(np.diff(base_pose_world[:, 2])))),
        manipulability_min=float(np.min(manip)),
        manipulability_mean=float(np.mean(manip)),
        # UR arms: the wrist is singular where sin q5 = 0, the elbow where sin q3 = 0.
        wrist_singularity_margin_min=float(np.min(np.abs(np.sin(q_rad[:, 4])))),
        elbow_singularity_margin_min=float(np.min(np.abs(np.sin(q_rad[:, 2])))),
        shoulder_singularity_margin_min_m=float(np.min(np.abs(shoulder_distances_m(kin,
                                                                                   q_rad)))),
        cyclic_residual=cyc,
        max_lateral_velocity_m_s=float(np.max(np.abs(lateral))) if lateral.size else 0.0,
        joint_limit_violation_rad=violation,
    )


def _times(t: np.ndarray, mask: np.ndarray, cap: int = 50) -> list[float]:
    return [float(x) for x in t[mask][:cap]]


def _span(t: np.ndarray, mask: np.ndarray) -> str:
    ts = t[mask]
    if ts.size == 0:
        return ""
    if ts.size == 1:
        return f"t = {ts[0]:.3f} s"
    return f"t = {ts[0]:.3f} .. {ts[-1]:.3f} s ({ts.size} samples)"


def _tracking_problems(problem: PlanningProblem, ee_position_world_m: np.ndarray,
                       ee_rotation_world: np.ndarray, slack: float) -> list[Diagnostic]:
    """Samples where an exact-mode plan misses its position or orientation tolerance."""
    out: list[Diagnostic] = []
    if problem.tracking.mode.value != "exact":
        return out
    assert problem.orientation is not None
    t = problem.t_s
    tol = problem.tracking.position_tolerance_m
    tracked = problem.tracked_mask
    err = np.where(tracked, np.linalg.norm(ee_position_world_m - problem.positions_world_m,
                                           axis=1), 0.0)
    bad = err > tol * (1 + 1e-3) + slack * 1e-3
    if np.any(bad):
        out.append(Diagnostic("position_error", f"position error above {tol * 1e3:.3g} mm "
                              f"at {_span(t, bad)}", _times(t, bad), float(err.max()), tol))
    tol_deg = problem.tracking.orientation_tolerance_deg
    ori = np.where(tracked, orientation_errors_deg(problem.target_rotations(),
                                                   ee_rotation_world, problem.orientation), 0.0)
    bad = ori > tol_deg * (1 + 1e-3) + 1e-6
    if np.any(bad):
        out.append(Diagnostic("orientation_error", f"orientation error above {tol_deg:.3g}"
                              f" deg at {_span(t, bad)}", _times(t, bad), float(ori.max()),
                              tol_deg))
    return out


def check_plan(problem: PlanningProblem, q_rad: np.ndarray, qdot_rad_s: np.ndarray,
               qddot_rad_s2: np.ndarray, base_pose_world: np.ndarray, base_cmd: np.ndarray,
               ee_position_world_m: np.ndarray, ee_rotation_world: np.ndarray,
               slack: float = 1e-6) -> list[Diagnostic]:
    """Every constraint a returned plan must satisfy; one :class:`Diagnostic` per violation.

    Tracking (exact mode), joint and base limits, the base commands reproducing the poses,
    the rest boundary and cyclicity. An empty list means the plan is valid.
    """
    assert problem.limits is not None and problem.orientation is not None
    lim = problem.limits
    t = problem.t_s
    h = np.diff(t)
    out = _tracking_problems(problem, ee_position_world_m, ee_rotation_world, slack)

    def limit(kind: str, values: np.ndarray, lo: np.ndarray | float, hi: np.ndarray | float,
              tt: np.ndarray) -> None:
        over = np.maximum(values - hi, lo - values)
        if over.ndim > 1:
            over = over.max(axis=1)
        bad = over > slack
        if np.any(bad):
            out.append(Diagnostic(kind, f"{kind.replace('_', ' ')} exceeded by "
                                  f"{over.max():.3g} at {_span(tt, bad)}", _times(tt, bad),
                                  float(over.max()), float(np.max(np.abs(hi)))))

    limit("joint_position_limit", q_rad, np.asarray(lim.q_min_rad), np.asarray(lim.q_max_rad), t)
    vq = np.asarray(lim.qdot_max_rad_s)
    limit("joint_speed_limit", qdot_rad_s, -vq, vq, t)
    aq = np.asarray(lim.qddot_max_rad_s2)
    limit("joint_acceleration_limit", qddot_rad_s2[:-1], -aq, aq, t[:-1])
    limit("base_speed_limit", base_cmd[:-1, 0], -lim.v_backward_max_m_s, lim.v_forward_max_m_s,
          t[:-1])
    limit("base_turn_rate_limit", base_cmd[:-1, 1], -lim.omega_max_rad_s, lim.omega_max_rad_s,
          t[:-1])
    if h.size >= 2:
        # over the shorter interval beside each step: the NLP's bound (a ramp at the limit
        # stays inside it, solver/base_commands.py)
        hm = np.minimum(h[:-1], h[1:])
        dv = np.diff(base_cmd[:-1], axis=0) / hm[:, None]
        limit("base_acceleration_limit", dv[:, 0], -lim.v_accel_max_m_s2, lim.v_accel_max_m_s2,
              t[1:-1])
        limit("base_angular_acceleration_limit", dv[:, 1], -lim.omega_accel_max_rad_s2,
              lim.omega_accel_max_rad_s2, t[1:-1])
    # The commands, held and integrated exactly, must reproduce the returned poses.
    replay = integrate_unicycle(base_pose_world[0], base_cmd, t)
    drift = np.linalg.norm(replay[:, :2] - base_pose_world[:, :2], axis=1)
    if np.max(drift) > 1e-6:
        bad = drift > 1e-6
        out.append(Diagnostic("base_command_mismatch", "integrating the base commands drifts "
                              f"{drift.max():.3g} m from the poses at {_span(t, bad)}",
                              _times(t, bad), float(drift.max()), 1e-6))
    qn = q_rad[:-1] + qdot_rad_s[:-1] * h[:, None] + 0.5 * qddot_rad_s2[:-1] * h[:, None] ** 2
    jdrift = np.max(np.abs(qn - q_rad[1:]))
    if jdrift > 1e-6:
        out.append(Diagnostic("joint_command_mismatch", f"integrating the joint accelerations "
                              f"drifts {jdrift:.3g} rad from the positions", [], float(jdrift),
                              1e-6))
    if problem.cyclic:
        d_pose = base_pose_world[-1] - base_pose_world[0]
        d_pose[2] = float(wrap_angle(d_pose[2]))
        res = max(np.max(np.abs(q_rad[-1] - q_rad[0])),
                  np.max(np.abs(qdot_rad_s[-1] - qdot_rad_s[0])), np.max(np.abs(d_pose)))
        if res > 1e-6:
            out.append(Diagnostic("cyclic_residual", f"last state differs from the first by "
                                  f"{res:.3g}", [float(t[-1])], float(res), 1e-6))
    elif problem.boundary.value == "rest":
        rest = max(np.max(np.abs(qdot_rad_s[[0, -1]])), np.max(np.abs(base_cmd[[0, -2]])))
        if rest > slack:
            out.append(Diagnostic("not_at_rest", f"boundary velocity {rest:.3g} instead of 0",
                                  [float(t[0]), float(t[-1])], float(rest), 0.0))
    return out



def _ee_world_batch(kin: RobotModel, q_rad: np.ndarray, base_pose_world: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ee_poses_world` for many states at once, through the CasADi FK mapped over them
    (a Python loop over Pinocchio costs ~20 us a state: 0.4 s at 2400 samples x 8)."""
    K = q_rad.shape[0]
    p_b, R_b = _batched(kin.fk_base)(q_rad)  # (K, 3), (K, 3, 3)
    c, s = np.cos(base_pose_world[:, 2]), np.sin(base_pose_world[:, 2])
    Rz = np.zeros((K, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    p = np.einsum("kij,kj->ki", Rz, p_b)
    p[:, :2] += base_pose_world[:, :2]
    return p, Rz @ R_b


def between_sample_errors(problem: PlanningProblem, t_dense: np.ndarray, states: np.ndarray
                          ) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Largest position (m) and orientation (deg) error of the end effector at dense states
    (K, nx) at times ``t_dense``, against the request's interpolant (linear, slerp), the
    instants (s) where either is beyond the request's tolerance, and per interval (N,) the
    larger of the two errors over its tolerance (0 where no instant falls)."""
    assert problem.orientation is not None
    n = problem.robot.n_joints
    p_ee, R_ee = _ee_world_batch(problem.robot, states[:, :n], states[:, 2 * n:])
    t = problem.t_s
    p_ref = interpolated_positions_m(problem, t_dense)
    # Only between two samples on the path (tracked or free knots; not on a run-up or
    # run-out).
    on_path = problem.followed_mask
    k = np.minimum(np.searchsorted(t, t_dense, side="right") - 1, t.size - 2)
    inside = on_path[k] & on_path[k + 1]
    e_pos = np.where(inside, np.linalg.norm(p_ee - p_ref, axis=1), 0.0)
    e_ori = np.zeros_like(e_pos)
    if problem.orientation is not OrientationMode.FREE:
        R_ref = _slerped_targets(problem, t_dense)
        e_ori = np.where(inside, orientation_errors_deg(R_ref, R_ee, problem.orientation), 0.0)
    tol = problem.tracking
    ratio = np.maximum(e_pos / tol.position_tolerance_m, e_ori / tol.orientation_tolerance_deg)
    beyond = ratio > BEYOND_TOLERANCE
    by_interval = np.zeros(t.size - 1)
    np.maximum.at(by_interval, k, ratio)
    return (float(np.max(e_pos, initial=0.0)), float(np.max(e_ori, initial=0.0)),
            t_dense[beyond], by_interval)


def chattering_intervals(qddot_rad_s2: np.ndarray, min_run: int, floor_rad_s2: float,
                         cyclic: bool = False) -> tuple[np.ndarray, int]:
    """Chatter of a plan's held accelerations (N+1, n; row k held over interval k, the last
    row unused): per interval (N,) whether it lies in a run of at least ``min_run``
    successive sign flips of one joint's acceleration (each above ``floor_rad_s2`` in
    magnitude, rad/s^2), and the longest such run of any joint (at most N when ``cyclic``:
    a closed path's runs go on round its wrap, from interval N-1 to 0)."""
    a = np.asarray(qddot_rad_s2, dtype=float)[:-1]
    N = a.shape[0]
    if cyclic:
        a = np.vstack([a, a])  # a run across the wrap is whole in the second copy's start
    big = np.abs(a) > floor_rad_s2
    flips = (a[1:] * a[:-1] < 0) & big[1:] & big[:-1]  # (M-1, n): between j and j+1
    out = np.zeros(N, dtype=bool)
    longest = 0
    for col in flips.T:
        # Runs of True as [start, end) of the flips; flips j..j+r-1 join intervals j..j+r.
        edges = np.diff(np.concatenate([[0], col.astype(np.int8), [0]]))
        for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1),
                              strict=True):
            run = min(int(end - start), N)
            longest = max(longest, run)
            if run >= min_run:
                out[np.arange(start, min(end + 1, start + N)) % N] = True
    return out, longest


def interpolated_positions_m(problem: PlanningProblem, t_s: np.ndarray) -> np.ndarray:
    """The request's positions (K, 3, world, m) at times ``t_s``, linear between its samples
    (held at its ends outside them)."""
    t = problem.t_s
    return np.column_stack([np.interp(t_s, t, problem.positions_world_m[:, i])
                            for i in range(3)])


def _slerped_targets(problem: PlanningProblem, t_s: np.ndarray) -> np.ndarray:
    """The request's target rotations (K, 3, 3) at times ``t_s`` (clipped to the path), see
    :func:`slerped_quats_xyzw`; identities when the request has no orientations."""
    if problem.orientations_xyzw is None:
        return np.repeat(np.eye(3)[None], t_s.size, axis=0)
    return quat_xyzw_to_matrix(slerped_quats_xyzw(problem, t_s))


def slerped_quats_xyzw(problem: PlanningProblem, t_s: np.ndarray) -> np.ndarray:
    """The request's target quaternions (K, 4, xyzw, unit) at times ``t_s`` (clipped to the
    path): slerp between the samples' quaternions either side, the shorter way (what scipy's
    ``Slerp`` gives, in plain numpy: it cost ~2 ms an answer at 100 samples); requires
    orientations."""
    t = problem.t_s
    assert problem.orientations_xyzw is not None
    quat = np.asarray(problem.orientations_xyzw, dtype=float)
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    tq = np.clip(t_s, t[0], t[-1])
    k = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    s = ((tq - t[k]) / (t[k + 1] - t[k]))[:, None]
    qa, qb = quat[k], quat[k + 1]
    dot = np.sum(qa * qb, axis=1, keepdims=True)
    qb = np.where(dot < 0.0, -qb, qb)
    angle = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    sin = np.sin(angle)
    near = sin < 1e-9  # (nearly) the same rotation: linear weights, then normalised
    safe = np.where(near, 1.0, sin)
    wa = np.where(near, 1.0 - s, np.sin((1.0 - s) * angle) / safe)
    wb = np.where(near, s, np.sin(s * angle) / safe)
    q = wa * qa + wb * qb
    return q / np.linalg.norm(q, axis=1, keepdims=True)


# A sample tracked right at the tolerance wobbles a little past it between samples: only 5 %
# beyond counts as straying.
BEYOND_TOLERANCE = 1.05
# Intervals per window of the dense evaluation: its arrays (8 instants an interval, every
# clearance row) then take ~20 MB whatever the sample count (205 MB at once at 12000 samples).
DENSE_WINDOW_INTERVALS = 1000


@dataclass(frozen=True)
class DenseMetrics:
    """A plan's figures between its samples (see :func:`dense_metrics`)."""

    clearance_min_m: float | None  # None: no clearance rows
    clearance_pair: str | None
    clearance_t_s: float | None
    position_error_between_max_m: float
    orientation_error_between_max_deg: float
    # Dense instants between samples beyond the tolerance: how many, the first 50, the last.
    beyond_tolerance_count: int = 0
    beyond_tolerance_t_s: tuple[float, ...] = ()
    beyond_tolerance_last_t_s: float | None = None
    # The same clearance at the instants the NLP constrains alone (the samples and midpoints,
    # among the dense ones): the smallest gap (m), its pair and time, and what falls short of
    # the required clearance there (collision on), as ``solver.clearance.clearance_report``
    # at 2 instants an interval gives them.
    constrained_clearance_min_m: float | None = None
    constrained_clearance_pair: str | None = None
    constrained_clearance_t_s: float | None = None
    clearance_shortfalls: tuple[Diagnostic, ...] = ()
    # (N,) per interval, the larger of the position and orientation errors between samples
    # over its tolerance (None: not evaluated; an array: left out of ==).
    between_ratio_by_interval: np.ndarray | None = dataclasses.field(default=None,
                                                                     compare=False)


def _window(problem: PlanningProblem, a: int, b: int) -> tuple[PlanningProblem, bool]:
    """``problem``'s samples ``a`` .. ``b`` (inclusive) as a problem of their own, open and
    without a fixed start (only the dense evaluation uses it), and whether it tracks any
    sample (a window of a run-up may not: its problem then says all, to be valid)."""
    sl = slice(a, b + 1)
    o = problem.orientations_xyzw
    tracked = None if problem.tracked is None else problem.tracked[sl]
    # The inserted marks too: a free knot is on the path (measured between samples).
    marks = None if problem.inserted is None else problem.inserted[sl]
    tracks = tracked is None or bool(tracked.any())
    sub = dataclasses.replace(problem, t_s=problem.t_s[sl],
                              positions_world_m=problem.positions_world_m[sl],
                              orientations_xyzw=None if o is None else o[sl],
                              tracked=tracked if tracks else None, cyclic=False, start=None,
                              inserted=marks)
    return sub, tracks


def dense_metrics(problem: PlanningProblem, q_rad: np.ndarray, qdot_rad_s: np.ndarray,
                  qddot_rad_s2: np.ndarray, base_pose_world: np.ndarray, base_cmd: np.ndarray,
                  window: int = DENSE_WINDOW_INTERVALS) -> DenseMetrics:
    """The smallest clearance (m, with its pair and time; at every dense instant and at the
    constrained ones, with the shortfalls there) and the largest tracking errors between
    samples (m, deg) of a plan's exact motion at ``DENSE_STEPS`` instants per interval,
    evaluated ``window`` intervals at a time so that memory stays bounded."""
    from solver.clearance import DENSE_STEPS, ClearanceScan, dense_motion

    rows = (q_rad, qdot_rad_s, qddot_rad_s2, base_pose_world, base_cmd)
    scan = ClearanceScan(problem, DENSE_STEPS)
    pos = ori = 0.0
    count, first, last = 0, [], None  # instants beyond the tolerance
    ratio = np.zeros(problem.n_intervals)
    for a in range(0, problem.n_intervals, window):
        b = min(a + window, problem.n_intervals)
        sub, tracks = _window(problem, a, b)
        part = tuple(x[a : b + 1] for x in rows)
        t_d, states = dense_motion(sub.t_s, *part, DENSE_STEPS)
        # A window's last sample is the next one's first instant: counted once.
        end = None if b == problem.n_intervals else -1
        t_d, states = t_d[:end], states[:end]
        scan.add(t_d, states, a * DENSE_STEPS)
        if tracks:
            p, o, t_out, by_interval = between_sample_errors(sub, t_d, states)
            pos, ori = max(pos, p), max(ori, o)
            ratio[a:b] = by_interval
            count += t_out.size
            first.extend(float(x) for x in t_out[:max(0, 50 - len(first))])
            last = float(t_out[-1]) if t_out.size else last
    every, checked = scan.report(), scan.report(constrained=True)
    return DenseMetrics(every.min_m, every.pair, every.t_s, pos, ori, count, tuple(first), last,
                        checked.min_m, checked.pair, checked.t_s, checked.shortfalls, ratio)
