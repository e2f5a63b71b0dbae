"""What the baselines share: turning sampled trajectories into a :class:`PlanResult`.

Metrics come from the core's ``solver.metrics.compute_metrics``, so that every method is
measured by the same code as mmplan's plans.
"""

from __future__ import annotations

import numpy as np

from robots.frames import matrix_to_quat_xyzw
from solver.metrics import compute_metrics
from solver.problem import PlanningProblem
from solver.result import PlanResult, Status, Trajectory


def forward_kinematics(problem: PlanningProblem, q: np.ndarray, base_pose: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    """World end-effector positions (N+1, 3) and rotations (N+1, 3, 3) with Pinocchio."""
    kin = problem.robot
    pos = np.empty((q.shape[0], 3))
    rot = np.empty((q.shape[0], 3, 3))
    for k in range(q.shape[0]):
        pos[k], rot[k] = kin.ee_world(q[k], base_pose[k])
    return pos, rot


def finish_result(problem: PlanningProblem, *, success: bool, status: Status, message: str,
                  iterations: int, build_time_s: float, solve_time_s: float,
                  solver_status: str, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray,
                  base_pose: np.ndarray, base_cmd: np.ndarray, objective: float | None = None,
                  guess_time_s: float = 0.0) -> PlanResult:
    """A :class:`PlanResult` with end-effector trajectories and metrics filled in."""
    t_s = problem.t_s
    pos, rot = forward_kinematics(problem, q, base_pose)
    trajectory = Trajectory(t_s.copy(), q, qdot, qddot, base_pose, base_cmd, pos,
                            matrix_to_quat_xyzw(rot),
                            compute_metrics(problem, q, qdot, qddot, base_pose, pos, rot))
    return PlanResult(
        success=success, status=status, message=message, iterations=iterations,
        build_time_s=build_time_s, solve_time_s=solve_time_s, guess_time_s=guess_time_s,
        ipopt_status=solver_status, t_s=t_s.copy(), trajectory=trajectory,
        objective=objective, joint_names=tuple(problem.robot.arm_joints))
