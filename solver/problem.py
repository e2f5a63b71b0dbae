"""The planning problem as plain data: SI units, world frame, no CasADi.

A problem is an end-effector reference sampled at time stamps ``t_s[0] < ... < t_s[N]``:
positions in the world frame (metres) and, optionally, orientations as unit quaternions in ROS
order [x, y, z, w]. Everything the planner needs beyond the reference (modes, weights,
tolerances, limits, a fixed start) has a default a user would expect.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from robots.frames import quat_xyzw_to_matrix
from robots.model import RobotModel, load_robot
from robots.spec import Limits


class ProblemError(ValueError):
    """A problem spec that cannot be planned as given: names the field and why."""

    def __init__(self, field_name: str, reason: str) -> None:
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


class OrientationMode(str, Enum):
    FULL = "full"  # the whole tool rotation must match
    TOOL_AXIS = "tool_axis"  # only the tool z axis must match (printing, painting)
    FREE = "free"  # position only


class TrackingMode(str, Enum):
    EXACT = "exact"  # tracking errors bounded by tolerances, as hard constraints
    WEIGHTED = "weighted"  # the seed's way: tracking error in the cost, times w3


class Knots(str, Enum):
    """Where the held accelerations may change besides the samples."""

    OFF = "off"  # at the samples only
    # Where a plan's accelerations flip sign interval after interval (chatter: with its
    # positions held tightly at every sample, a double integrator's velocity error passes on
    # with a factor -1 an interval), free knots at those intervals' midpoints, untracked, and
    # the plan refined onto them from itself (Planner._calm): there the factor is about
    # -0.17 a half interval. The answer has the knots too (``knot_samples``).
    AUTO = "auto"


class BetweenSamples(str, Enum):
    """Exact tracking between samples, within twice the tolerances, against the request's own
    interpolant (linear positions, slerp orientations)."""

    OFF = "off"  # the samples only
    # The samples first; where that plan strays beyond twice the tolerance between them,
    # samples of the interpolant inserted and the plan refined onto them from itself, round
    # after round (solver/subdivide.py, Planner._hold_between); the plan before stays if that
    # fails or passes closer to a singularity. The answer has the inserted samples too.
    AUTO = "auto"
    # Each interval's midpoint held too, from the start, but next to a corner the tool
    # cannot round (:mod:`solver.corners`), where the samples alone hold.
    ON = "on"


class Boundary(str, Enum):
    REST = "rest"  # non-cyclic plans start and end with qdot = 0, v = omega = 0
    FREE = "free"  # boundary velocities are free


# UR arms: the wrist is singular where sin q5 = 0, the elbow where sin q3 = 0. Below this
# margin of |sin| the cost term weights.singularity grows, and a returned plan that passes
# closer says where (solver.explain).
SINGULARITY_MARGIN = 0.15
# The shoulder is singular where the wrist passes over joint 1's axis (in the arm's plane,
# RobotModel.shoulder_distance_sx): at 0.1 m from it a tool crossing the arm's plane at
# 0.3 m/s takes shoulder_pan to about 3 rad/s, its speed limit.
SHOULDER_MARGIN_M = 0.10
# The least base acceleration limit (m/s^2, rad/s^2) a request may set.
MIN_BASE_ACCEL = 1e-3
# Samples may be no closer than this (s).
MIN_SAMPLE_SPACING_S = 1e-4


@dataclass(frozen=True)
class Weights:
    """Cost weights. Each term is a time integral, so a weight means the same at any N.

    cost = smoothness * int ||qddot||^2 dt + base_motion * int (v^2 + base_turn_m2 omega^2) dt
           + jerk * int ||d qddot / dt||^2 dt (successive intervals' change)
           (+ tracking * int (||e_p||^2 + orientation error) dt in weighted mode)
    """

    smoothness: float = 1.0  # w1, per (rad/s^2)^2 s
    base_motion: float = 1.0  # w2, per (m/s)^2 s
    tracking: float = 1.0e4  # w3, per m^2 s (weighted mode only)
    base_turn_m2: float = 0.1  # c: turning costs like moving at sqrt(c) m per rad
    # Pull towards the initial guess' arm posture, per rad^2 s. Small, but it keeps the arm on
    # the guess' branch and halves Ipopt's iterations on the seed's paths.
    posture: float = 0.01
    # Keeping the wrist, elbow and shoulder away from their singularities, per s: (0.15 -
    # s sin q)^2 / 0.15^2 for q5 and q3 where positive, s the side of the singularity the guess
    # is on (1 at the singularity), and ten times (0.1 m - s d)^2 / (0.1 m)^2 for the wrist's
    # distance d from the shoulder's axis (transcription._singularity_penalty). With it the
    # ellipse's and the infinity symbol's wrists keep 0.09 / 0.08 m from the shoulder's axis
    # (0.04 m / crossing it without the shoulder term). At 0.01 the seed triangle's wrist
    # keeps |sin q5| >= 0.25 (0 samples under 0.15; off: down to 0.0003, 17 samples under),
    # 44 iterations instead of 56. The ellipse and the infinity symbol cannot leave it at
    # their smoothness' price (even at weight 10, 59 / 63 of their 100 samples stay under
    # 0.15: tool level, 0.5-0.9 m above the shoulder), and the plans say so. Stronger weights
    # slow warm re-plans: the push against a wrist that cannot move is held by the
    # orientation rows' multipliers (up to 680 at 0.1, 8 at 0), whose tiny tolerance ball is
    # highly curved: the ellipse at 81 samples re-planned warm 1 cm higher took 10
    # iterations off, 13 at 0.01, 71 at 0.1 (a cold plan 30-38; before the shoulder's part,
    # with it the seed ellipse's 100 samples take 10).
    singularity: float = 0.01
    # The change of the arm's accelerations between successive intervals, per (rad/s^3)^2 s:
    # int ||dqddot/dt||^2 dt with dqddot/dt = (qddot_k+1 - qddot_k) / h. Without it an arm
    # that cannot move more smoothly flips its accelerations every interval (chattering). Off
    # by default: the seed paths no longer chatter (the triangle's longest run of flips is 5
    # intervals, at its corners; ellipse and infinity none). On the triangle 0.01 changes
    # little (31 -> 27 flips), 0.1 halves them (16, 54 -> 65 iterations), 1 gives 15 for 107
    # iterations and 1.5x the smoothness cost; the hard saved case 088 no longer solved
    # within its budget at 0.01.
    jerk: float = 0.0

    def check(self) -> None:
        for name in ("smoothness", "base_motion", "tracking", "base_turn_m2", "posture",
                     "singularity", "jerk"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0:
                raise ProblemError(f"weights.{name}", f"must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class Tracking:
    """How closely the end effector must follow the reference."""

    mode: TrackingMode = TrackingMode.EXACT
    position_tolerance_m: float = 1.0e-3
    orientation_tolerance_deg: float = 0.5
    # Exact mode: between samples too (see BetweenSamples). Auto by default: samples inserted
    # where a plan strays (solver/subdivide.py). Holding the midpoints instead (auto until
    # the fourteenth session) kept 2 of 29 straying robustness plans within twice the
    # tolerance; inserting samples, 17 of 30 (and the seed triangle: 7.7 -> 1.55 mm).
    between_samples: BetweenSamples = BetweenSamples.AUTO
    knots: Knots = Knots.AUTO

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "knots", Knots(self.knots))
        except ValueError:
            raise ProblemError("tracking.knots",
                               f"must be 'off' or 'auto', got {self.knots!r}") from None
        # True / False (the library's and the service's earlier boolean) mean on / off.
        value = self.between_samples
        if isinstance(value, bool):
            value = BetweenSamples.ON if value else BetweenSamples.OFF
        try:
            object.__setattr__(self, "between_samples", BetweenSamples(value))
        except ValueError:
            raise ProblemError("tracking.between_samples",
                               f"must be 'off', 'auto' or 'on', got {value!r}") from None
        try:  # the library's callers may name the mode as the service does
            object.__setattr__(self, "mode", TrackingMode(self.mode))
        except ValueError:
            raise ProblemError("tracking.mode",
                               f"must be 'exact' or 'weighted', got {self.mode!r}") from None

    def check(self) -> None:
        if not (1e-6 <= self.position_tolerance_m <= 1.0):
            raise ProblemError("tracking.position_tolerance_m",
                               f"must be in [1e-6, 1] m, got {self.position_tolerance_m}")
        if not (1e-4 <= self.orientation_tolerance_deg <= 90.0):
            raise ProblemError("tracking.orientation_tolerance_deg",
                               f"must be in [1e-4, 90] deg, got {self.orientation_tolerance_deg}")


@dataclass(frozen=True)
class FixedStart:
    """A start the plan must begin at: base pose [x, y, phi] (m, m, rad) and/or joint angles."""

    base_pose_world: tuple[float, float, float] | None = None
    q_rad: tuple[float, ...] | None = None


MAX_OBSTACLES = 32


class ObstacleShape(str, Enum):
    BOX = "box"  # edges size_m, turned by yaw_rad about world z
    SPHERE = "sphere"  # radius_m
    CYLINDER = "cylinder"  # upright: radius_m, height_m


@dataclass(frozen=True)
class Obstacle:
    """An obstacle in the world frame, metres and radians; ``center_m`` is its middle."""

    shape: ObstacleShape
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float] | None = None  # box
    yaw_rad: float = 0.0  # box
    radius_m: float | None = None  # sphere, cylinder
    height_m: float | None = None  # cylinder

    def check(self, field_name: str) -> None:
        """Raises :class:`ProblemError` naming ``field_name`` (e.g. environment.obstacles.0)."""
        _finite_vector(f"{field_name}.center", self.center_m, 3)
        if not math.isfinite(self.yaw_rad):
            raise ProblemError(f"{field_name}.yaw", "must be finite")
        needs = {ObstacleShape.BOX: ("size_m",), ObstacleShape.SPHERE: ("radius_m",),
                 ObstacleShape.CYLINDER: ("radius_m", "height_m")}[ObstacleShape(self.shape)]
        for name in needs:
            value = getattr(self, name)
            label = f"{field_name}.{name.removesuffix('_m')}"
            if value is None:
                raise ProblemError(label, f"a {ObstacleShape(self.shape).value} needs it")
            values = _finite_vector(label, value, 3) if name == "size_m" else [value]
            if any(not math.isfinite(v) or v <= 0 or v > 100 for v in values):
                raise ProblemError(label, "must be finite, > 0 and at most 100 m")


@dataclass(frozen=True)
class Environment:
    """What the robot must keep clear of besides itself: the floor (z = 0) and obstacles."""

    floor: bool = True
    obstacles: tuple[Obstacle, ...] = ()

    def check(self) -> None:
        if len(self.obstacles) > MAX_OBSTACLES:
            raise ProblemError("environment.obstacles",
                               f"at most {MAX_OBSTACLES} obstacles, got {len(self.obstacles)}")
        for i, obstacle in enumerate(self.obstacles):
            obstacle.check(f"environment.obstacles.{i}")


@dataclass(frozen=True)
class Collision:
    """Clearance the plan keeps, at every sample and between samples (metres).

    ``clearance_m`` from the robot's own body (the MiR, the top module), the floor and every
    obstacle, the base included; ``self_clearance_m`` between two of the arm's links (with
    ``self_collision``); the tool's spheres keep ``tool_clearance_m`` from obstacles and the
    floor instead, and none at samples where the requested tool point itself is that close
    to one (the task puts the tool there: printing on a table, painting the floor).
    """

    enabled: bool = True
    clearance_m: float = 0.02
    self_collision: bool = True
    tool_clearance_m: float = 0.0
    # Between two arm links the spheres themselves are the margin: they enclose every link's
    # shapes, over them by up to 35 mm along the link tubes (robots/geometry.py).
    self_clearance_m: float = 0.0

    def check(self) -> None:
        for name in ("clearance_m", "tool_clearance_m", "self_clearance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 0.5):
                raise ProblemError(f"collision.{name}", f"must be in [0, 0.5] m, got {value}")


def _finite_vector(field_name: str, value: object, n: int) -> list[float]:
    try:
        values = [float(v) for v in value]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ProblemError(field_name, f"must be {n} numbers") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ProblemError(field_name, f"must be {n} finite numbers")
    return values


@dataclass
class PlanningProblem:
    """An end-effector pose trajectory to plan a whole-body motion for.

    ``t_s``: (N+1,) strictly increasing seconds; ``positions_world_m``: (N+1, 3);
    ``orientations_xyzw``: optional (N+1, 4), normalised here. ``limits``: None means the robot's
    defaults. ``orientation``: None means ``full`` with orientations and ``free`` without.
    """

    t_s: np.ndarray
    positions_world_m: np.ndarray
    orientations_xyzw: np.ndarray | None = None
    robot: RobotModel = field(default_factory=lambda: load_robot("ur5e_mir100"))
    orientation: OrientationMode | None = None
    cyclic: bool = False
    boundary: Boundary = Boundary.REST
    start: FixedStart | None = None
    weights: Weights = field(default_factory=Weights)
    tracking: Tracking = field(default_factory=Tracking)
    limits: Limits | None = None
    environment: Environment = field(default_factory=Environment)
    collision: Collision = field(default_factory=Collision)
    # (N+1,) which samples the end effector must follow; None: all. Untracked samples (a
    # run-up from rest, a run-out to rest, see solver/schedule.py) keep every limit and
    # clearance but no tracking.
    tracked: np.ndarray | None = None
    # (N+1,) which samples are not the request's own but inserted on its interpolant where a
    # plan strayed between them (tracking.between_samples auto, solver/subdivide.py), or where
    # it chattered (tracking.knots auto: free knots, untracked); None: none. Only a label: the
    # tracked ones are planned and tracked like the others.
    inserted: np.ndarray | None = None
    max_solve_time_s: float = 60.0
    max_iterations: int = 1000

    def __post_init__(self) -> None:
        if not isinstance(self.robot, RobotModel):
            raise TypeError(f"robot must be a RobotModel (robots.model.load_robot), got "
                            f"{type(self.robot).__name__}")
        spec = self.robot.spec
        t = np.asarray(self.t_s, dtype=float).ravel()
        if t.size < 2:
            raise ProblemError("trajectory.times", "needs at least 2 time stamps")
        if not np.all(np.isfinite(t)):
            raise ProblemError("trajectory.times", "must be finite")
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0))
            raise ProblemError("trajectory.times",
                               f"must be strictly increasing (times[{k + 1}] <= times[{k}])")
        # 0.1 ms apart at t ~ 3000 s rounds below it: a relative tolerance.
        if np.min(dt) < MIN_SAMPLE_SPACING_S * (1.0 - 1e-6):
            k = int(np.argmin(dt))
            raise ProblemError("trajectory.times", f"samples closer than 0.1 ms apart (t = "
                               f"{t[k]:.6f} and {t[k + 1]:.6f} s)")
        self.t_s = t
        p = np.asarray(self.positions_world_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != t.size:
            raise ProblemError("trajectory.positions",
                               f"must be {t.size} rows of 3 (one per time stamp), got "
                               f"shape {tuple(p.shape)}")
        if not np.all(np.isfinite(p)):
            raise ProblemError("trajectory.positions", "must be finite")
        self.positions_world_m = p
        if self.orientations_xyzw is not None:
            o = np.asarray(self.orientations_xyzw, dtype=float)
            if o.ndim != 2 or o.shape[1] != 4 or o.shape[0] != t.size:
                raise ProblemError("trajectory.orientations",
                                   f"must be {t.size} rows of 4 [x, y, z, w], got shape "
                                   f"{tuple(o.shape)}")
            if not np.all(np.isfinite(o)):
                raise ProblemError("trajectory.orientations", "must be finite")
            norms = np.linalg.norm(o, axis=1)
            if np.any(norms < 1e-9):
                k = int(np.argmax(norms < 1e-9))
                raise ProblemError("trajectory.orientations", f"row {k} has zero norm")
            self.orientations_xyzw = o / norms[:, None]
        if self.orientation is None:
            self.orientation = (OrientationMode.FREE if self.orientations_xyzw is None
                                else OrientationMode.FULL)
        self.orientation = OrientationMode(self.orientation)
        if self.orientation is not OrientationMode.FREE and self.orientations_xyzw is None:
            raise ProblemError("orientation",
                               f"mode {self.orientation.value!r} needs trajectory.orientations")
        self.boundary = Boundary(self.boundary)
        self.weights.check()
        self.tracking.check()
        self.environment.check()
        self.collision.check()
        if self.limits is None:
            self.limits = spec.limits
        self._check_limits(spec.arm_joints)
        if self.start is not None:
            self._check_start(spec.n_joints)
        if self.cyclic:
            gap = float(np.linalg.norm(p[-1] - p[0]))
            if gap > self.tracking.position_tolerance_m:
                raise ProblemError(
                    "cyclic", f"a cyclic plan needs a closed path: the last position is "
                    f"{gap:.4g} m from the first (repeat the first sample at the end)")
            if self.orientation is not OrientationMode.FREE:
                R = self.target_rotations()
                ang = rotation_angle_deg(R[0], R[-1], self.orientation)
                if ang > self.tracking.orientation_tolerance_deg:
                    raise ProblemError("cyclic", f"the last orientation is {ang:.3g} deg from "
                                       "the first; a cyclic plan needs a closed path")
        if self.tracked is not None:
            mask = np.asarray(self.tracked, dtype=bool).ravel()
            if mask.shape != t.shape or not mask.any():
                raise ProblemError("tracked", f"needs {t.size} flags, at least one true")
            if not mask.all() and self.tracking.mode is TrackingMode.WEIGHTED:
                # The weighted cost follows every sample's target: it would pull the tool
                # to an untracked sample's placeholder.
                raise ProblemError("tracked", "untracked samples need tracking.mode 'exact'")
            self.tracked = mask
        if self.inserted is not None:
            marks = np.asarray(self.inserted, dtype=bool).ravel()
            if marks.shape != t.shape:
                raise ProblemError("inserted", f"needs {t.size} flags")
            self.inserted = marks
        if not (0 < self.max_solve_time_s <= 3600):
            raise ProblemError("max_solve_time_s", "must be in (0, 3600] s")

    def _check_limits(self, joints: tuple[str, ...]) -> None:
        n = len(joints)
        lim = self.limits
        assert lim is not None
        for name in ("q_min_rad", "q_max_rad", "qdot_max_rad_s", "qddot_max_rad_s2"):
            vals = np.asarray(getattr(lim, name), dtype=float)
            if vals.shape != (n,) or not np.all(np.isfinite(vals)):
                raise ProblemError(f"limits.{name}", f"needs {n} finite values")
        inverted = np.flatnonzero(np.asarray(lim.q_min_rad) >= np.asarray(lim.q_max_rad))
        if inverted.size:
            names = ", ".join(joints[i] for i in inverted)
            raise ProblemError("limits.q_min_rad", f"must be below q_max_rad for every joint; "
                               f"not for {names}")
        for name in ("qdot_max_rad_s", "qddot_max_rad_s2"):
            if np.any(np.asarray(getattr(lim, name)) <= 0):
                raise ProblemError(f"limits.{name}", "must be > 0")
        for name in ("v_forward_max_m_s", "v_backward_max_m_s", "omega_max_rad_s"):
            value = float(getattr(lim, name))
            if not math.isfinite(value) or value < 0:
                raise ProblemError(f"limits.{name}", "must be finite and >= 0")
        # The base's commands ramp at these: a zero would never let a command change, and
        # the answer's 50 Hz ramps (solver.base_commands) need them to take a bounded time.
        for name in ("v_accel_max_m_s2", "omega_accel_max_rad_s2"):
            value = float(getattr(lim, name))
            if not math.isfinite(value) or value < MIN_BASE_ACCEL:
                raise ProblemError(f"limits.{name}", f"must be finite and >= {MIN_BASE_ACCEL:g}")
        if not float(lim.base_ramp_error_m) > 0:  # inf: no bound on the command steps
            raise ProblemError("limits.base_ramp_error_m", "must be > 0 (inf: no bound)")

    def _check_start(self, n: int) -> None:
        start = self.start
        assert start is not None and self.limits is not None
        if start.base_pose_world is not None:
            b = np.asarray(start.base_pose_world, dtype=float)
            if b.shape != (3,) or not np.all(np.isfinite(b)):
                raise ProblemError("start.base", "must be 3 finite numbers [x, y, phi]")
        if start.q_rad is not None:
            q = np.asarray(start.q_rad, dtype=float)
            if q.shape != (n,) or not np.all(np.isfinite(q)):
                raise ProblemError("start.joints", f"must be {n} finite joint angles")
            lo, hi = np.asarray(self.limits.q_min_rad), np.asarray(self.limits.q_max_rad)
            if np.any(q < lo) or np.any(q > hi):
                raise ProblemError("start.joints", "outside the joint position limits")

    @property
    def tracked_mask(self) -> np.ndarray:
        """(N+1,) True at the samples the end effector must follow."""
        return (np.ones(self.t_s.size, dtype=bool) if self.tracked is None
                else np.asarray(self.tracked, dtype=bool))

    @property
    def inserted_mask(self) -> np.ndarray:
        """(N+1,) True at the samples inserted on the request's interpolant."""
        return (np.zeros(self.t_s.size, dtype=bool) if self.inserted is None
                else np.asarray(self.inserted, dtype=bool))

    @property
    def knot_mask(self) -> np.ndarray:
        """(N+1,) True at the free knots: samples inserted on the request's interpolant and
        not tracked (tracking.knots auto)."""
        return self.inserted_mask & ~self.tracked_mask

    @property
    def followed_mask(self) -> np.ndarray:
        """(N+1,) True at the samples on the request's path: the tracked ones and the free
        knots (on its interpolant too); between two of them the plan is measured against it."""
        return self.tracked_mask | self.inserted_mask

    @property
    def n_intervals(self) -> int:
        return int(self.t_s.size - 1)

    def target_rotations(self) -> np.ndarray:
        """(N+1, 3, 3) target rotations in the world frame (identity rows when none given)."""
        if self.orientations_xyzw is None:
            return np.repeat(np.eye(3)[None], self.t_s.size, axis=0)
        return quat_xyzw_to_matrix(self.orientations_xyzw)


def rotation_angle_deg(R_des: np.ndarray, R: np.ndarray, mode: OrientationMode) -> float:
    """Orientation error in degrees: the rotation angle (full) or the tool-z angle (tool_axis)."""
    if mode is OrientationMode.TOOL_AXIS:
        c = float(np.dot(R_des[:, 2], R[:, 2]))
    elif mode is OrientationMode.FULL:
        c = (float(np.trace(R_des.T @ R)) - 1.0) / 2.0
    else:
        return 0.0
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def midpoint_references(problem: PlanningProblem) -> tuple[np.ndarray, np.ndarray]:
    """The request's own interpolant at each interval's midpoint: positions (N, 3), linear,
    and rotations (N, 3, 3), slerp (identity rows without orientations)."""
    p = problem.positions_world_m
    R = problem.target_rotations()
    p_mid = 0.5 * (p[:-1] + p[1:])
    # R_k exp(log(R_k^T R_k+1) / 2), by Rodrigues from the relative rotation's axis and angle.
    rel = np.einsum("kji,kjl->kil", R[:-1], R[1:])
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    w = 0.5 * np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                        rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    sin = np.linalg.norm(w, axis=1)
    axis = np.where(sin[:, None] > 1e-12, w / np.maximum(sin, 1e-300)[:, None], 0.0)
    half = 0.5 * angle
    K = np.zeros((axis.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    half_rot = (np.eye(3)[None] + np.sin(half)[:, None, None] * K
                + (1 - np.cos(half))[:, None, None] * (K @ K))
    return p_mid, R[:-1] @ half_rot
