"""The plan result, in the spirit of SciPy's ``OptimizeResult``.

Rows are per time stamp. Commands are zero-order hold: row k of ``qddot_rad_s2`` and
``base_cmd`` is held from ``t_s[k]`` to ``t_s[k+1]``; the last row is the command after the last
sample (zeros at rest, the first row when cyclic). Everything here is immutable: a result is
built once, from the solve's data, and never changed afterwards. A :class:`PlanResult` has a
:class:`Trajectory` (whose arrays are never None) whenever a solve produced one, successful or
not; ``attempts`` records each strategy the planner tried, as data.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum

import numpy as np

from solver.problem import PlanningProblem


class Status(str, Enum):
    SOLVED = "solved"
    SOLVED_ACCEPTABLE = "solved_acceptable"  # Ipopt's acceptable level; constraints re-checked
    UNREACHABLE = "unreachable"  # some target is out of reach for every base pose
    INFEASIBLE = "infeasible"  # the limits and tolerances admit no plan
    IN_COLLISION = "in_collision"  # the path itself runs through an obstacle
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


@dataclass(frozen=True)
class Diagnostic:
    """One reason a plan failed or one thing that binds: what, at which time stamps, how much."""

    kind: str  # e.g. "unreachable", "position_error", "joint_speed_limit"
    message: str
    t_s: tuple[float, ...] | list[float] = ()
    value: float | None = None  # the worst value (m, deg, rad/s, ...)
    limit: float | None = None

    def as_dict(self) -> dict[str, object]:
        return {"kind": self.kind, "message": self.message, "t_s": list(self.t_s),
                "value": self.value, "limit": self.limit}


@dataclass(frozen=True)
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
    wrist_singularity_margin_min: float  # min |sin q5| over the samples (0: singular)
    elbow_singularity_margin_min: float  # min |sin q3|
    # min |shoulder distance| (m): the wrist_3 joint's origin from joint 1's axis in the arm's
    # plane (RobotModel.shoulder_distance_sx; 0: the shoulder singular)
    shoulder_singularity_margin_min_m: float
    cyclic_residual: float | None  # max |state(t_N) - state(t_0)| (phi modulo 2 pi)
    max_lateral_velocity_m_s: float  # from the poses: nonholonomic residual
    joint_limit_violation_rad: float  # >= 0; 0 when every q is inside its limits
    # The smallest gap between the robot's collision spheres and anything they must keep
    # clear of (m), at the samples and between them, with the pair and when (None: no rows).
    # The largest tracking errors between samples (8 instants per interval, the plan's exact
    # motion against the request's interpolant: linear positions, slerp orientations).
    position_error_between_max_m: float | None = None
    orientation_error_between_max_deg: float | None = None
    clearance_min_m: float | None = None
    clearance_pair: str | None = None
    clearance_t_s: float | None = None

    def as_dict(self) -> dict[str, object]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class WarmStart:
    """Primal and dual values of a solve, to warm-start a re-solve of the same structure."""

    key: tuple
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    q_posture: np.ndarray  # the posture reference the solve used
    # False for a plan refined in stretches (solver.solve._repair): its multipliers are
    # zeros, and a warm start from them took 3x a cold plan (2400 samples: 33 iterations,
    # 4.7 s against 1.6 s), so such a plan seeds nothing and a re-plan goes cold.
    multipliers: bool = True
    # Where its plan inserted samples on the request's interpolant (tracking.between_samples
    # auto, tracking.knots auto): (M, 3) rows of the request's interval (index), the fraction
    # of it, and 1 for a free knot (untracked), else 0. A re-plan
    # of a request with as many samples inserts them at the same places of its own intervals,
    # so that it has this plan's structure (its clock may differ: a later layer of a print).
    inserted_at: np.ndarray | None = None


class Strategy(str, Enum):
    """The ways the planner makes a plan, each tried as one or more attempts."""

    WARM = "warm"  # from a previous plan's primal and dual values
    COARSE_TO_FINE = "coarse_to_fine"  # refined from a plan of every few samples
    # the stretches where that plan, resampled, breaks a row of the full grid planned again
    COARSE_REPAIR = "coarse_repair"
    FOLLOW = "follow"  # cold, base heading along the path tangent
    LINE = "line"  # cold, constant heading along the path's principal direction
    PARK = "park"  # cold, base standing still
    FOLLOW_TOOL_YAW = "follow_tool_yaw"  # cold, follow with the IK held to the full quaternions
    LAST_RESORT_COARSE = "last_resort_coarse"  # coarse-to-fine from every other sample
    LAST_RESORT_OPEN = "last_resort_open"  # a cyclic path planned open, then its loop closed
    # the path planned without the singularity term (weights.singularity 0)
    LAST_RESORT_NO_SINGULARITY = "last_resort_no_singularity"
    # the path planned with the base's command steps free of limits.base_ramp_error_m's bound
    # (its acceleration limits kept), where the failed plan pressed against it
    LAST_RESORT_RAMPS = "last_resort_ramps"
    # that plan planned again from itself with free knots beside its steps, the bound held
    SPREAD_STEPS = "spread_steps"
    # a plan that strayed between samples planned again from itself with samples inserted
    # there (tracking.between_samples auto)
    BETWEEN_SAMPLES = "between_samples"
    # a plan whose accelerations chattered planned again from itself with free knots at
    # those intervals' midpoints (tracking.knots auto)
    KNOTS = "knots"
    # a plan whose elbow came within the singularity margin where its start kept it clear,
    # planned again from that start with the margin as bounds there
    SINGULARITY_MARGINS = "singularity_margins"


@dataclass(frozen=True)
class Attempt:
    """One solve of the planner: which strategy, how it ended, its Ipopt iterations, its wall
    time (initial guess and solve, seconds), the number of samples it planned and, of its
    time, the seconds inside Ipopt (its iterations with the function evaluations; the rest
    is the guess, the bounds and the result's checks)."""

    strategy: Strategy
    status: Status
    iterations: int
    seconds: float
    n_samples: int
    ipopt_s: float = 0.0

    def as_dict(self) -> dict[str, object]:
        return {"strategy": self.strategy.value, "status": self.status.value,
                "iterations": self.iterations, "seconds": self.seconds,
                "n_samples": self.n_samples, "ipopt_s": self.ipopt_s}


@dataclass(frozen=True)
class Trajectory:
    """A plan's motion and its metrics: one row per time stamp, none of it ever None.

    ``base_pose_world`` is (x, y, phi) in the world; ``base_cmd`` (v m/s, omega rad/s) row k is
    held from t_k to t_k+1; the end-effector pose is from Pinocchio FK of the returned joints.
    """

    t_s: np.ndarray
    q_rad: np.ndarray  # (N+1, n)
    qdot_rad_s: np.ndarray
    qddot_rad_s2: np.ndarray
    base_pose_world: np.ndarray  # (N+1, 3)
    base_cmd: np.ndarray  # (N+1, 2)
    ee_position_world_m: np.ndarray
    ee_orientation_xyzw: np.ndarray
    metrics: Metrics


@dataclass(frozen=True)
class PlanResult:
    """The outcome of planning one problem (see the module docstring)."""

    success: bool
    status: Status
    message: str
    iterations: int  # Ipopt iterations of every attempt
    build_time_s: float  # one-time NLP builds (0 when the cached NLPs were reused)
    solve_time_s: float  # the rest of the plan: initial guesses + Ipopt
    guess_time_s: float
    ipopt_status: str
    t_s: np.ndarray
    trajectory: Trajectory | None = None
    diagnostics: tuple[Diagnostic, ...] = ()
    attempts: tuple[Attempt, ...] = ()
    objective: float | None = None
    warm_start: WarmStart | None = None  # this plan's values, to warm-start a re-plan
    warm_started: bool = False  # whether this plan came from a given warm start
    joint_names: tuple[str, ...] = ()
    # The problem whose samples the plan's rows are: the one given, with the samples it
    # inserted on the request's interpolant if any (tracking.between_samples auto); set on
    # every result a Planner returns. Pair the plan with it, not with the given problem.
    problem: PlanningProblem | None = None

    @property
    def has_trajectory(self) -> bool:
        return self.trajectory is not None

    def _traj(self) -> Trajectory:
        if self.trajectory is None:
            raise AttributeError(f"a {self.status.value} result has no trajectory")
        return self.trajectory

    def __getattr__(self, name: str) -> object:
        # Shorthands for the trajectory's fields (result.q_rad, result.metrics, ...); an
        # AttributeError when the result has no trajectory.
        if name in _TRAJECTORY_FIELDS:
            return getattr(self._traj(), name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


_TRAJECTORY_FIELDS = frozenset(f.name for f in fields(Trajectory)) - {"t_s"}
