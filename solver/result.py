"""The plan result, in the spirit of SciPy's ``OptimizeResult``.

Rows are per time stamp. Commands are zero-order hold: row k of ``qddot_rad_s2`` and
``base_cmd`` is held from ``t_s[k]`` to ``t_s[k+1]``; the last row is the command after the last
sample (zeros at rest, the first row when cyclic).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np


class Status(str, Enum):
    SOLVED = "solved"
    SOLVED_ACCEPTABLE = "solved_acceptable"  # Ipopt's acceptable level; constraints re-checked
    UNREACHABLE = "unreachable"  # some target is out of reach for every base pose
    INFEASIBLE = "infeasible"  # the limits and tolerances admit no plan
    MAX_ITERATIONS = "max_iterations"
    TIME_LIMIT = "time_limit"
    NUMERICAL_ERROR = "numerical_error"


_IPOPT_STATUS = {
    "Solve_Succeeded": Status.SOLVED,
    "Solved_To_Acceptable_Level": Status.SOLVED_ACCEPTABLE,
    "Feasible_Point_Found": Status.SOLVED_ACCEPTABLE,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Restoration_Failed": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
}


def status_from_ipopt(return_status: str) -> Status:
    """Map Ipopt's return status string onto :class:`Status`."""
    return _IPOPT_STATUS.get(return_status, Status.NUMERICAL_ERROR)


@dataclass
class Diagnostic:
    """One reason a plan failed or one thing that binds: what, at which time stamps, how much."""

    kind: str  # e.g. "unreachable", "position_error", "joint_speed_limit"
    message: str
    t_s: list[float] = field(default_factory=list)
    value: float | None = None  # the worst value (m, deg, rad/s, ...)
    limit: float | None = None

    def as_dict(self) -> dict[str, object]:
        return {"kind": self.kind, "message": self.message, "t_s": self.t_s,
                "value": self.value, "limit": self.limit}


@dataclass
class Metrics:
    """Quality figures of a plan, recomputed from the returned trajectories with Pinocchio."""

    position_error_mean_m: list[float]  # per axis x, y, z: mean |e|
    position_error_max_m: list[float]
    position_error_rmse_m: list[float]
    position_error_norm_max_m: float
    orientation_error_mean_deg: float
    orientation_error_max_deg: float
    smoothness: float  # sum ||qddot||^2 dt, rad^2/s^3
    peak_qdot_rad_s: list[float]
    peak_qddot_rad_s2: list[float]
    base_path_length_m: float
    base_rotation_rad: float  # total |dphi|
    manipulability_min: float
    manipulability_mean: float
    cyclic_residual: float | None  # max |state(t_N) - state(t_0)| (phi modulo 2 pi)
    max_lateral_velocity_m_s: float  # from the poses: nonholonomic residual
    joint_limit_violation_rad: float  # >= 0; 0 when every q is inside its limits

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


@dataclass
class WarmStart:
    """Primal and dual values of a solve, to warm-start a re-solve of the same structure."""

    key: tuple
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    q_posture: np.ndarray  # the posture reference the solve used


@dataclass
class PlanResult:
    success: bool
    status: Status
    message: str
    iterations: int
    build_time_s: float  # one-time NLP build (0 when the cached NLP was reused)
    solve_time_s: float  # the rest of the plan: initial guess + Ipopt
    guess_time_s: float
    ipopt_status: str
    t_s: np.ndarray
    q_rad: np.ndarray | None = None  # (N+1, n)
    qdot_rad_s: np.ndarray | None = None
    qddot_rad_s2: np.ndarray | None = None
    base_pose_world: np.ndarray | None = None  # (N+1, 3) x, y, phi
    base_cmd: np.ndarray | None = None  # (N+1, 2) v m/s, omega rad/s
    ee_position_world_m: np.ndarray | None = None
    ee_orientation_xyzw: np.ndarray | None = None
    metrics: Metrics | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    objective: float | None = None
    warm_start: WarmStart | None = None  # this plan's values, to warm-start a re-plan
    warm_started: bool = False  # whether this plan came from a given warm start
    joint_names: tuple[str, ...] = ()

    @property
    def has_trajectory(self) -> bool:
        return self.q_rad is not None
