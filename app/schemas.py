"""The JSON schema of the service: strict request models and the response models.

Requests are validated strictly: a boolean or a string where a number belongs is rejected (an
integer is a number), every number must be finite (Python's JSON reader accepts ``NaN`` and
``Infinity``) and within generous bounds (|x| <= 10^6, time stamps |t| <= 10^10 s), rows must
have the right length and unknown keys are errors. What the schema
cannot see (increasing times, row counts matching the time stamps, closed cyclic paths, limits
that fit the robot) the core's :class:`solver.problem.PlanningProblem` checks; its errors come
back as 422 naming the same field.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

# Every number is finite and of a sensible size: far past anything a robot meets (1000 km,
# 10^6 rad/s, weights of 10^6), yet small enough that no square, product or integral of them
# overflows in the planner. Time stamps may be absolute (e.g. seconds since the epoch).
BIG = 1e6
BIG_TIME_S = 1e10
Finite = Annotated[float, Field(allow_inf_nan=False, ge=-BIG, le=BIG)]
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0, le=BIG)]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0, le=BIG)]
TimeStamp = Annotated[float, Field(allow_inf_nan=False, ge=-BIG_TIME_S, le=BIG_TIME_S)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Quat = Annotated[list[Finite], Field(min_length=4, max_length=4)]
PerJoint = Annotated[list[Finite], Field(min_length=1, max_length=32)]

# A hard ceiling on array lengths in the schema itself; the service's own (lower) limit is the
# setting MMPLAN_MAX_SAMPLES, checked after parsing.
SCHEMA_MAX_SAMPLES = 1_000_000


class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")


class TrajectoryIn(_Strict):
    """The end-effector reference: one row per time stamp, world frame, SI units."""

    times: Annotated[list[TimeStamp], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES)] = \
        Field(description="N+1 >= 2 time stamps in seconds, strictly increasing, at least "
              "0.1 ms apart, spanning at most 10^6 s")
    positions: Annotated[list[Vec3], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES)] = Field(
        description="(N+1) x 3 positions [x, y, z] in metres, world frame")
    orientations: Annotated[list[Quat], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES)] | None \
        = Field(None, description="optional (N+1) x 4 quaternions [x, y, z, w] (ROS order); "
                "normalised on input, a zero-norm row is rejected")


class StartIn(_Strict):
    """A start the plan must begin at; either part may be left out."""

    base: Vec3 | None = Field(None, description="base pose [x, y, phi] (m, m, rad), world frame")
    joints: PerJoint | None = Field(None, description="arm joint angles (rad), one per joint")


class WeightsIn(_Strict):
    """Cost weights; each term is a time integral, so a weight means the same at any N."""

    smoothness: NonNegative | None = Field(None, description="w1: on the integral of |qddot|^2")
    base_motion: NonNegative | None = Field(
        None, description="w2: on the integral of v^2 + base_turn_m2 * omega^2")
    tracking: NonNegative | None = Field(
        None, description="w3: on the tracking error (tracking.mode 'weighted' only)")
    base_turn_m2: NonNegative | None = Field(
        None, description="how much turning the base costs against driving it (m^2 per rad^2)")
    posture: NonNegative | None = Field(
        None, description="pull towards the initial guess' arm posture (per rad^2 s; default "
        "0.01): keeps the arm on one elbow/wrist branch")


class TrackingIn(_Strict):
    mode: Literal["exact", "weighted"] | None = Field(
        None, description="'exact': errors bounded by the tolerances (hard constraints); "
        "'weighted': the error is a cost term times weights.tracking")
    position_tolerance_m: Positive | None = Field(None, description="per-axis position bound (m)")
    orientation_tolerance_deg: Positive | None = Field(None, description="orientation bound (deg)")


class LimitsIn(_Strict):
    """Overrides of the robot's limits; a per-joint field takes one value per joint or one value
    for all joints. Left out means the robot's own limit (see GET /robots/{name})."""

    q_min_rad: PerJoint | Finite | None = None
    q_max_rad: PerJoint | Finite | None = None
    qdot_max_rad_s: PerJoint | Finite | None = None
    qddot_max_rad_s2: PerJoint | Finite | None = None
    v_forward_max_m_s: NonNegative | None = None
    v_backward_max_m_s: NonNegative | None = None
    omega_max_rad_s: NonNegative | None = None
    v_accel_max_m_s2: NonNegative | None = None
    omega_accel_max_rad_s2: NonNegative | None = None


class PlanRequest(_Strict):
    """A whole-body planning request: an end-effector pose trajectory and how to follow it."""

    robot: Annotated[str, Field(min_length=1, max_length=100)] = Field(
        "ur5e_mir100", description="a name from GET /robots")
    trajectory: TrajectoryIn
    orientation: Literal["full", "tool_axis", "free"] | None = Field(
        None, description="which part of the orientation to follow; default 'full' when "
        "orientations are given, else 'free'")
    cyclic: bool = Field(False, description="the plan ends in the state it starts in (closed "
                         "path: repeat the first sample at the end)")
    boundary: Literal["rest", "free"] = Field(
        "rest", description="when not cyclic: start and end at rest, or free end velocities")
    start: StartIn | None = None
    weights: WeightsIn | None = None
    tracking: TrackingIn | None = None
    limits: LimitsIn | None = None
    max_solve_time_s: Positive | None = Field(
        None, description="time budget of this plan in seconds (initial guess and solve; the "
        "one-time NLP build of a new request shape comes on top); capped by the server's "
        "setting")
    max_iterations: Annotated[int, Field(ge=1, le=100000)] | None = Field(
        None, description="Ipopt iteration cap of each solve (default 1000; a cold plan's "
        "first initial guess gets at most 400 of them and each further guess 250 before the "
        "next is tried)")
    warm_start_plan_id: Annotated[str, Field(pattern=r"^[0-9a-f]{32}$")] | None = Field(
        None, description="the plan_id of an earlier plan of the same shape (sample count, "
        "orientation and tracking mode, cyclic, robot) to start from: a re-plan of a nudged or "
        "shifted path then takes a few iterations. An unknown or expired id, or a plan of "
        "another shape, is planned cold and the message says so")


# ----------------------------------------------------------------------------------- responses


class Duration(BaseModel):
    """builtin_interfaces/Duration."""

    sec: int
    nanosec: int


class Header(BaseModel):
    stamp: Duration
    frame_id: str


class JointTrajectoryPoint(BaseModel):
    positions: list[float]
    velocities: list[float]
    accelerations: list[float]
    effort: list[float]
    time_from_start: Duration


class JointTrajectory(BaseModel):
    """trajectory_msgs/JointTrajectory; the header stamp is zero (start when received)."""

    header: Header
    joint_names: list[str]
    points: list[JointTrajectoryPoint]


class Vector3(BaseModel):
    x: float
    y: float
    z: float


class Twist(BaseModel):
    """geometry_msgs/Twist: linear.x = v (m/s), angular.z = omega (rad/s), the rest zero."""

    linear: Vector3
    angular: Vector3


class TimedTwist(BaseModel):
    """A base command to publish on cmd_vel at time_from_start and hold until the next one."""

    time_from_start: Duration
    twist: Twist


class RosPlan(BaseModel):
    joint_trajectory: JointTrajectory
    base_commands: list[TimedTwist] = Field(
        description="geometry_msgs/Twist per time stamp, zero-order hold")
    base_frame_id: str = Field(description="the frame cmd_vel is expressed in")


class Joints(BaseModel):
    positions: list[list[float]] = Field(description="(N+1) x n joint angles (rad)")
    velocities: list[list[float]] = Field(description="(N+1) x n (rad/s)")
    accelerations: list[list[float]] = Field(
        description="(N+1) x n (rad/s^2); row k is held from t_k to t_k+1")


class Base(BaseModel):
    poses: list[list[float]] = Field(description="(N+1) x [x, y, phi] (m, m, rad), world frame")
    velocities: list[list[float]] = Field(
        description="(N+1) x [v, omega] (m/s, rad/s); row k is the command held from t_k to "
        "t_k+1; the last row is the command after the last sample (zeros, or the first row "
        "when cyclic)")


class EndEffector(BaseModel):
    positions: list[list[float]] = Field(description="achieved (N+1) x [x, y, z] (m)")
    orientations: list[list[float]] = Field(description="achieved (N+1) x [x, y, z, w]")


class SolverInfo(BaseModel):
    iterations: int
    ipopt_status: str
    build_time_s: float = Field(description="one-time NLP build (0 when the cached one was used)")
    solve_time_s: float = Field(description="the rest of the plan: initial guess plus solve")
    guess_time_s: float = Field(description="the initial guess (part of solve_time_s)")
    objective: float | None = None


class DiagnosticOut(BaseModel):
    kind: str
    message: str
    t_s: list[float] = Field(description="time stamps where it happens (s)")
    value: float | None = Field(None, description="the worst value (m, deg, rad/s, ...)")
    limit: float | None = None


class PlanResponse(BaseModel):
    """A plan: arrays have one row per time stamp of the request."""

    status: str = Field(description="'solved' or 'solved_acceptable'")
    message: str
    robot: str
    joint_names: list[str]
    times: list[float]
    joints: Joints
    base: Base
    end_effector: EndEffector
    metrics: dict[str, Any] = Field(description="tracking errors, smoothness, peaks, base path, "
                                    "manipulability, cyclic residual; recomputed from the plan")
    diagnostics: list[DiagnosticOut] = Field(description="limits that bind and other notes")
    solver: SolverInfo
    ros: RosPlan
    plan_id: str | None = Field(
        None, description="names this plan for a later request's warm_start_plan_id (kept "
        "while the server holds it: the most recent plans, see the warm_start_* settings)")


class ErrorDetail(BaseModel):
    loc: list[str | int] = Field(description="where: e.g. ['body', 'trajectory', 'times', 3]")
    msg: str
    type: str


class ErrorResponse(BaseModel):
    """Every error: a machine-readable ``status`` and a message for people, plus where it is."""

    status: str = Field(description="invalid_request | malformed_json | unknown_robot | "
                        "unreachable | infeasible | time_limit | max_iterations | "
                        "numerical_error | busy | worker_died | body_too_large | "
                        "unsupported_media_type | not_found | method_not_allowed | "
                        "internal_error")
    message: str
    detail: list[ErrorDetail] | None = Field(None, description="invalid fields (422, 400)")
    diagnostics: list[DiagnosticOut] | None = Field(
        None, description="where a plan failed: time stamps, distances (422)")
    solver: SolverInfo | None = None
    known_robots: list[str] | None = Field(None, description="with unknown_robot (404)")


class RobotLimits(BaseModel):
    q_min_rad: list[float]
    q_max_rad: list[float]
    qdot_max_rad_s: list[float]
    qddot_max_rad_s2: list[float]
    v_forward_max_m_s: float
    v_backward_max_m_s: float
    omega_max_rad_s: float
    v_accel_max_m_s2: float
    omega_accel_max_rad_s2: float


class Mount(BaseModel):
    xyz_m: list[float] = Field(description="arm base in the mobile base frame")
    rpy_rad: list[float]


class RobotInfo(BaseModel):
    name: str
    description: str
    joint_names: list[str]
    ee_frame: str
    base_frame: str = Field(description="the URDF root: on the floor at the wheel axle centre")
    limits: RobotLimits
    mount: Mount
    q_nominal_rad: list[float]
    frames: list[str]
    urdf_file: str
    geometry: dict[str, Any] = Field(
        description="the planner's collision model (robots/geometry.py): spheres on the arm "
        "(centres in their link's frame), boxes and spheres on the base (in base_footprint), "
        "the sphere pairs kept apart; metres, radians")


class RobotSummary(BaseModel):
    name: str
    description: str
    joint_names: list[str]
    ee_frame: str


class Health(BaseModel):
    status: str = Field(description="'ok' when every worker process is alive, else 'degraded'")
    version: str
    workers: int
    workers_alive: int
    busy: int
    queued: int
    capacity: int = Field(description="requests accepted at once (workers + queue); past it 503")
