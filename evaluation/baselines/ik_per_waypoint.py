"""The seed's KDL comparison (its section 5.2): inverse kinematics waypoint by waypoint.

The base trajectory is given (the report takes mmplan's) and stays fixed. For each waypoint the
arm target is the desired pose expressed in the base frame, and the joints are found by a
Newton-Raphson iteration on the pose error, as KDL's ``ChainIkSolverPos_NR`` does, with its
velocity solver's pseudo-inverse replaced by damped least squares (robust next to
singularities). As KDL's plain NR solver, the iteration ignores the joint limits; each solution
is then shifted by whole turns, joint by joint, to lie inside the limits and closest to the
previous waypoint's (revolute joints with a full-turn range), so the sequence stays
continuous. Each waypoint is seeded with the previous solution; the first with ``q_seed``.
Joint velocities and accelerations are finite differences of the solutions
(``numpy.gradient``: central inside, one-sided at the ends).

The pose error is six-dimensional in ``full`` orientation mode (translation and the rotation
vector ``log(R_target R^T)``), position plus the tool-axis misalignment in ``tool_axis`` mode,
and position only in ``free`` mode.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import pinocchio as pin

from evaluation.baselines.common import finish_result
from robots.frames import rot_z
from solver.problem import OrientationMode, PlanningProblem
from solver.result import PlanResult, Status

MAX_ITER = 100  # KDL's default
EPS = 1e-6  # KDL's default
DAMPING = 1e-2
MAX_STEP_RAD = 0.5  # per iteration, largest joint change (keeps jumps near singularities sane)


def _pose_error(p: np.ndarray, R: np.ndarray, p_t: np.ndarray, R_t: np.ndarray,
                mode: OrientationMode) -> np.ndarray:
    e_p = p_t - p
    if mode is OrientationMode.FULL:
        e_r = pin.log3(R_t @ R.T)
    elif mode is OrientationMode.TOOL_AXIS:
        z, z_t = R[:, 2], R_t[:, 2]
        axis = np.cross(z, z_t)
        s = np.linalg.norm(axis)
        ang = np.arctan2(s, float(np.dot(z, z_t)))
        e_r = axis * (ang / s) if s > 1e-12 else np.zeros(3)
    else:
        return e_p
    return np.concatenate([e_p, e_r])


def ik_pose(problem: PlanningProblem, p_target_base: np.ndarray, R_target_base: np.ndarray,
            q_seed: np.ndarray, max_iter: int = MAX_ITER, eps: float = EPS,
            damping: float = DAMPING) -> tuple[np.ndarray, int, bool]:
    """Joint angles reaching a base-frame target from ``q_seed``: (q, iterations, converged)."""
    kin = problem.robot
    lim = problem.limits
    assert lim is not None
    lo, hi = np.asarray(lim.q_min_rad), np.asarray(lim.q_max_rad)
    mode = problem.orientation or OrientationMode.FREE
    seed = np.asarray(q_seed, dtype=float)
    q = seed.copy()
    for it in range(max_iter + 1):
        M = kin.ee_base(q)
        e = _pose_error(M.translation, M.rotation, p_target_base, R_target_base, mode)
        if np.max(np.abs(e)) < eps:
            return _near(q, seed, lo, hi), it, True
        if it == max_iter:
            break
        J = kin.arm_jacobian(q)[: e.size]
        dq = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(e.size), e)
        big = np.max(np.abs(dq))
        if big > MAX_STEP_RAD:
            dq *= MAX_STEP_RAD / big
        q = q + dq
    return _near(q, seed, lo, hi), max_iter, False


def _near(q: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``q`` shifted by whole turns per joint to lie closest to ``ref``, inside the limits."""
    out = q.copy()
    for j in range(q.size):
        cands = q[j] + 2 * np.pi * np.arange(-3, 4)
        inside = cands[(cands >= lo[j] - 1e-9) & (cands <= hi[j] + 1e-9)]
        pool = inside if inside.size else cands
        out[j] = pool[np.argmin(np.abs(pool - ref[j]))]
    return out


def solve_ik_per_waypoint(problem: PlanningProblem, base_pose_world: np.ndarray,
                          base_cmd: np.ndarray, q_seed: np.ndarray | None = None,
                          progress: bool = False, label: str = "") -> PlanResult:
    """Arm by IK per waypoint on the fixed base trajectory ``base_pose_world`` (N+1, 3)."""
    t0 = time.perf_counter()
    base = np.asarray(base_pose_world, dtype=float)
    if base.shape != (problem.t_s.size, 3):
        raise ValueError(f"base_pose_world must be ({problem.t_s.size}, 3), got {base.shape}")
    seed = np.asarray(problem.robot.spec.q_nominal_rad if q_seed is None else q_seed,
                      dtype=float)
    R_w = problem.target_rotations()
    n = problem.t_s.size
    q = np.empty((n, seed.size))
    total_it, failed = 0, []
    for k in range(n):
        x, y, phi = base[k]
        Rz_t = rot_z(phi).T
        p_b = Rz_t @ (problem.positions_world_m[k] - np.array([x, y, 0.0]))
        q[k], it, ok = ik_pose(problem, p_b, Rz_t @ R_w[k], seed)
        total_it += it
        if not ok:
            failed.append(k)
        seed = q[k]
    t = problem.t_s
    qdot = np.gradient(q, t, axis=0)
    qddot = np.gradient(qdot, t, axis=0)
    solve_time = time.perf_counter() - t0
    success = not failed
    message = ("every waypoint converged" if success else
               f"{len(failed)} of {n} waypoints did not converge (first at t = "
               f"{t[failed[0]]:.3f} s)")
    if progress:
        print(f"  ik_per_waypoint {label}: {message}, {total_it} iterations, "
              f"{solve_time:.2f} s", file=sys.stderr, flush=True)
    return finish_result(
        problem, success=success, status=Status.SOLVED if success else Status.NUMERICAL_ERROR,
        message=message, iterations=total_it, build_time_s=0.0, solve_time_s=solve_time,
        solver_status="NR" if success else "NR:not_converged", q=q, qdot=qdot, qddot=qddot,
        base_pose=base.copy(), base_cmd=np.asarray(base_cmd, dtype=float).copy())
