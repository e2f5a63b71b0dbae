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
BaseAccel = Annotated[float, Field(allow_inf_nan=False, ge=1e-3, le=BIG)]  # solver.problem
TimeStamp = Annotated[float, Field(allow_inf_nan=False, ge=-BIG_TIME_S, le=BIG_TIME_S)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Quat = Annotated[list[Finite], Field(min_length=4, max_length=4)]
PerJoint = Annotated[list[Finite], Field(min_length=1, max_length=32)]

# A hard ceiling on array lengths in the schema itself; the service's own (lower) limit is the
# setting MMPLAN_MAX_SAMPLES, checked after parsing. The per-sample arrays stop at their first
# invalid item (fail_fast): a million bad items would otherwise each become an error object,
# seconds of work on the event loop before the 422 (7.6 s for a 6 MB body of nulls).
SCHEMA_MAX_SAMPLES = 1_000_000


class _Strict(BaseModel):
    model_config = ConfigDict(strict=True, extra="forbid")


class TrajectoryIn(_Strict):
    """The end-effector reference: one row per time stamp, world frame, SI units."""

    times: Annotated[list[TimeStamp], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES,
                                            fail_fast=True)] = \
        Field(description="N+1 >= 2 time stamps in seconds, strictly increasing, at least "
              "0.1 ms apart, spanning at most 10^6 s")
    positions: Annotated[list[Vec3], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES,
                                           fail_fast=True)] = Field(
        description="(N+1) x 3 positions [x, y, z] in metres, world frame")
    orientations: Annotated[list[Quat], Field(min_length=2, max_length=SCHEMA_MAX_SAMPLES,
                                              fail_fast=True)] | None \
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
    singularity: NonNegative | None = Field(
        None, description="keeps the wrist, elbow and shoulder away from their singularities "
        "(the shoulder: the wrist within 0.1 m of its axis, ten times the weight): |sin q5|, "
        "|sin q3| under 0.15 cost (0.15 - |sin|)^2 / 0.15^2 per s on the side of the "
        "singularity the initial guess is on, more on the other (default 0.01: keeps the seed "
        "triangle's wrist at |sin q5| >= 0.25; 0: off). Where "
        "the path allows no posture that far, the plan says where it passes closer "
        "(diagnostics near_wrist_singularity, near_elbow_singularity)")
    posture: NonNegative | None = Field(
        None, description="pull towards the initial guess' arm posture (per rad^2 s; default "
        "0.01): keeps the arm on one elbow/wrist branch")
    jerk: NonNegative | None = Field(
        None, description="on the integral of |d qddot / dt|^2, the arm's acceleration change "
        "between successive samples (per (rad/s^3)^2 s; default 0: off). Calms accelerations "
        "that flip sign from interval to interval (seed triangle at 0.1: 31 -> 16 flips)")


class TrackingIn(_Strict):
    mode: Literal["exact", "weighted"] | None = Field(
        None, description="'exact': errors bounded by the tolerances (hard constraints); "
        "'weighted': the error is a cost term times weights.tracking")
    position_tolerance_m: Positive | None = Field(None, description="per-axis position bound (m)")
    orientation_tolerance_deg: Positive | None = Field(None, description="orientation bound (deg)")
    between_samples: Literal["off", "auto", "on"] | bool | None = Field(
        None, description="exact mode, between samples, against the request's own interpolant "
        "(linear positions, slerp orientations): 'auto' (default) plans the samples first and, "
        "where the plan strays beyond twice the tolerances between them, inserts samples of "
        "the interpolant there and plans again from it (up to three rounds), keeping the plan "
        "before if that fails or passes closer to a singularity: the answer's times then "
        "include the inserted samples (listed in 'inserted_samples'); 'on' holds twice the "
        "tolerances at each interval's midpoint too, except next to corners the tool cannot "
        "round (the plan names them); 'off' the samples only. true / false mean on / off")
    knots: Literal["off", "auto"] | None = Field(
        None, description="exact mode: 'auto' (default) plans the samples first and, where "
        "that plan's held accelerations flip sign 5 or more times running (chatter: at "
        "tight tolerances a velocity error passes from interval to interval with a factor "
        "-1), plans again from it with free knots at those intervals' midpoints (untracked, "
        "listed in 'knot_samples'), keeping the plan before if that fails, chatters as much, "
        "strays further between samples or passes closer to a singularity; 'off' the "
        "accelerations change at the samples only")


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
    # The base's commands ramp at these: a zero would never let a command change, and the
    # answer's 50 Hz ramps need them to take a bounded time.
    v_accel_max_m_s2: BaseAccel | None = None
    omega_accel_max_rad_s2: BaseAccel | None = None
    base_ramp_error_m: Positive | None = Field(
        None, description="the lag (m) a base driver ramping at the acceleration limits may add "
        "to the path; bounds the step between successive base commands (default 0.001 whatever "
        "the tracking tolerance; set to a tighter tolerance it keeps the ramps within it, but "
        "its smaller steps make some paths much harder to plan)")


Size = Annotated[float, Field(allow_inf_nan=False, gt=0, le=100)]
Margin = Annotated[float, Field(allow_inf_nan=False, ge=0, le=0.5)]
MAX_OBSTACLES = 32


class BoxIn(_Strict):
    """A box in the world frame: its middle, edge lengths (m), turned by yaw about z."""

    shape: Literal["box"]
    center: Vec3 = Field(description="middle of the box [x, y, z] (m), world frame")
    size: Annotated[list[Size], Field(min_length=3, max_length=3)] = Field(
        description="edge lengths [x, y, z] (m) before the yaw, each in (0, 100]")
    yaw: Finite = Field(0.0, description="turn about world z (rad)")


class SphereIn(_Strict):
    shape: Literal["sphere"]
    center: Vec3 = Field(description="centre [x, y, z] (m), world frame")
    radius: Size = Field(description="radius (m), in (0, 100]")


class CylinderIn(_Strict):
    """An upright cylinder (axis along world z)."""

    shape: Literal["cylinder"]
    center: Vec3 = Field(description="middle of the cylinder [x, y, z] (m), world frame")
    radius: Size = Field(description="radius (m), in (0, 100]")
    height: Size = Field(description="height along z (m), in (0, 100]")


ObstacleIn = Annotated[BoxIn | SphereIn | CylinderIn, Field(discriminator="shape")]


class EnvironmentIn(_Strict):
    """What the robot keeps clear of besides itself, world frame, metres."""

    floor: bool = Field(True, description="keep the arm above the floor plane z = 0")
    obstacles: Annotated[list[ObstacleIn], Field(max_length=MAX_OBSTACLES)] = Field(
        default_factory=list, description=f"at most {MAX_OBSTACLES} boxes, spheres and "
        "upright cylinders; arm and base keep the clearance from each")


class CollisionIn(_Strict):
    """Collision avoidance: on by default with the robot's own body, itself and the floor."""

    enabled: bool = Field(True, description="keep clear at every sample and midpoint")
    clearance_m: Margin | None = Field(
        None, description="margin from the robot's body, the floor and obstacles (default "
        "0.02 m)")
    self: bool = Field(True, description="keep the arm's links apart from each other")
    tool_clearance_m: Margin | None = Field(
        None, description="margin of the tool's collision spheres from obstacles and the floor "
        "(default 0); none at samples where the requested tool point itself is that close "
        "(the task puts the tool there)")
    self_clearance_m: Margin | None = Field(
        None, description="margin between the arm's own links (default 0: the collision "
        "spheres already enclose each link)")


class RosOptionsIn(_Strict):
    """How the answer's ROS messages name joints and frames for the robot's drivers, and the
    base driver's ramps its command stream is shaped for."""

    joint_prefix: Annotated[str, Field(pattern=r"^([A-Za-z0-9_][A-Za-z0-9_/]{0,63})?$")] = Field(
        "", description="the UR driver's tf_prefix (e.g. 'ur_'): put before every arm joint "
        "name and arm frame (base_link, base, tool0) in the ROS messages")
    world_frame_id: Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_/]{0,99}$")] = Field(
        "odom", description="the fixed frame of every pose and path: 'odom' (the base's "
        "odometry, default) or 'map'")
    driver_v_accel_m_s2: BaseAccel | None = Field(
        None, description="the base driver's own linear acceleration limit (m/s^2), which the "
        "50 Hz command stream is shaped for; default the request's limits.v_accel_max_m_s2 "
        "(set it when the plan's limits are gentler than the driver's ramps)")
    driver_omega_accel_rad_s2: BaseAccel | None = Field(
        None, description="the base driver's own angular acceleration limit (rad/s^2), as "
        "driver_v_accel_m_s2; default limits.omega_accel_max_rad_s2")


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
    environment: EnvironmentIn | None = None
    collision: CollisionIn | None = None
    ros: RosOptionsIn | None = None
    max_solve_time_s: Positive | None = Field(
        None, description="time budget of this plan in seconds (initial guess and solve; the "
        "one-time NLP build of a new request shape comes on top); capped by the server's "
        "setting")
    laps: Annotated[int, Field(ge=1, le=100)] = Field(
        1, description="rounds of a cyclic path in one plan (the time stamps of lap k are "
        "those of the path shifted by k periods)")
    approach_s: Annotated[float, Field(allow_inf_nan=False, ge=0, le=600)] | None = Field(
        None, description="a run-up of this many seconds before the first time stamp: the plan "
        "begins at rest (at `start`, the robot's current state, when given) and reaches the "
        "path's first sample by its time stamp, the tool free but every limit and clearance "
        "kept; the answer's times then begin before the request's")
    end_at_rest: bool = Field(
        False, description="a cyclic path: end at rest after a run-out (run_out_s, default "
        "2 s) instead of in its first state, so that the last point does not move (open paths "
        "end at rest anyway with boundary 'rest'; so does a cyclic path with approach_s, "
        "after the same default run-out)")
    run_out_s: Annotated[float, Field(allow_inf_nan=False, ge=0, le=600)] | None = Field(
        None, description="a run-out to rest of this many seconds after the last time stamp "
        "(default 2 s on a cyclic path with end_at_rest or approach_s, else none; 0: a cyclic "
        "path with approach_s then stops at its last sample)")
    max_iterations: Annotated[int, Field(ge=1, le=100000)] | None = Field(
        None, description="Ipopt iteration cap of each solve (default 1000; a cold plan's "
        "first initial guess gets at most 400 of them and each further guess 250 before the "
        "next is tried)")
    warm_start_plan_id: Annotated[str, Field(pattern=r"^[0-9a-f]{32}$")] | None = Field(
        None, description="the plan_id of an earlier plan of the same shape (sample count, "
        "orientation and tracking mode, cyclic, robot, weights.jerk zero or not) to start "
        "from: a re-plan of a nudged or "
        "shifted path then takes a few iterations. An unknown or expired id, or a plan of "
        "another shape, is planned cold and the message says so")


# ----------------------------------------------------------------------------------- responses


class Duration(BaseModel):
    """builtin_interfaces/Duration: sec + nanosec * 1e-9 seconds, 0 <= nanosec < 10^9."""

    sec: int
    nanosec: int


class Time(BaseModel):
    """builtin_interfaces/Time. In this answer an instant after the plan's start (the request's
    first time stamp): a publisher adds its own start instant T0; 0 in a JointTrajectory's
    header means "start when received"."""

    sec: int
    nanosec: int


class Header(BaseModel):
    """std_msgs/Header."""

    stamp: Time
    frame_id: str


class JointTrajectoryPoint(BaseModel):
    """trajectory_msgs/JointTrajectoryPoint: positions and velocities of the plan, accelerations
    and effort empty, so the controller interpolates the cubic that is the plan's own motion."""

    positions: list[float]
    velocities: list[float]
    accelerations: list[float] = Field(description="empty: the controller's cubic through "
                                       "positions and velocities reproduces the plan exactly")
    effort: list[float]
    time_from_start: Duration


class JointTrajectory(BaseModel):
    """trajectory_msgs/JointTrajectory; the header stamp is zero (start when received)."""

    header: Header
    joint_names: list[str] = Field(description="the arm's joints with the request's "
                                   "ros.joint_prefix (the UR driver's tf_prefix)")
    points: list[JointTrajectoryPoint]


class JointTolerance(BaseModel):
    """control_msgs/JointTolerance (0: the controller's own value, negative: none)."""

    name: str
    position: float
    velocity: float
    acceleration: float


class FollowJointTrajectoryGoal(BaseModel):
    """control_msgs/FollowJointTrajectory goal with the UR driver's tolerances (0.2 rad on the
    path, 0.1 rad at the goal, 0.6 s goal time); a sender sets trajectory.header.stamp to the
    common start T0."""

    trajectory: JointTrajectory
    path_tolerance: list[JointTolerance]
    goal_tolerance: list[JointTolerance]
    goal_time_tolerance: Duration


class ArmActions(BaseModel):
    ros1: str = Field(description="ur_robot_driver's FollowJointTrajectory action")
    ros2: str = Field(description="the UR ROS 2 driver's FollowJointTrajectory action")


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


class BaseCommandRamp(BaseModel):
    """The base driver's acceleration limits the command stream is shaped for (the plan's
    limits.v_accel_max_m_s2 and limits.omega_accel_max_rad_s2; the MiR driver's 2.0 and 2.5)."""

    v_accel_m_s2: float = Field(description="linear.x ramp limit (m/s^2)")
    omega_accel_rad_s2: float = Field(description="angular.z ramp limit (rad/s^2)")


class TwistStamped(BaseModel):
    """geometry_msgs/TwistStamped (Jazzy's diff_drive_controller): header.stamp is the time from
    the plan start the command begins at, frame_id the base frame; when re-publishing the held
    command, stamp it with the instant it is sent (the controller drops commands older than its
    cmd_vel_timeout)."""

    header: Header
    twist: Twist


class Point(BaseModel):
    x: float
    y: float
    z: float


class Quaternion(BaseModel):
    x: float
    y: float
    z: float
    w: float


class Pose(BaseModel):
    position: Point
    orientation: Quaternion


class PoseStamped(BaseModel):
    header: Header
    pose: Pose


class NavPath(BaseModel):
    """nav_msgs/Path in the world frame; each pose stamped with its time from the plan start."""

    header: Header
    poses: list[PoseStamped]


class ArmMount(BaseModel):
    """Where ur_description's base_link sits in the base frame (a fixed joint's origin)."""

    parent: str
    child: str
    xyz_m: list[float]
    rpy_rad: list[float] = Field(description="URDF roll, pitch, yaw (rad)")


class RosFrames(BaseModel):
    """The frames as the drivers name them: mir_description's base_footprint / base_link (no
    prefix), ur_description's base_link / base / tool0 (with ros.joint_prefix)."""

    world: str = Field(description="ros.world_frame_id: the frame of every pose and path")
    base: str = Field(description="the MiR's base_footprint: cmd_vel's frame, odom's child")
    base_link: str = Field(description="the MiR's base_link (the same pose as base_footprint)")
    arm_base_link: str = Field(description="ur_description's base_link (REP-103, x forward)")
    arm_base: str = Field(description="ur_description's base: the UR controller's Base, DH "
                          "frame 0, base_link turned by pi about z")
    tool: str = Field(description="ur_description's tool0 (the flange, DH frame 6)")
    urdf: dict[str, str] = Field(description="this service's URDF frames -> the drivers' "
                                 "names (its arm base_link is ur_description's base)")
    arm_mount: ArmMount | None = None


class RosPlan(BaseModel):
    """The plan as ROS messages (JSON layouts of the ROS 2 messages). Times are from the plan's
    start: the sender picks T0 and starts the arm's goal and the base commands at it."""

    joint_trajectory: JointTrajectory
    follow_joint_trajectory_goal: FollowJointTrajectoryGoal
    arm_action: ArmActions
    base_commands: list[TimedTwist] = Field(
        description="the base command stream: geometry_msgs/Twist on the base_command_rate_hz "
        "tick grid from the plan start (0, 0.02, ... s), an entry where the command changes, "
        "each held until the next (the first at 0). Each step of the plan's own commands "
        "(base.velocities) is a ramp within base_command_ramp, shifted so that a driver which "
        "latches the newest command at those ticks and ramps to it at those limits covers the "
        "plan's base path (measured on the seed triangle: 0.37 mm from the planned arcs at "
        "most, where the plan's own commands would lag by 8.1 mm); it extends past the last "
        "sample until the ramp to the command after it is complete")
    base_commands_stamped: list[TwistStamped] = Field(
        description="the same commands as geometry_msgs/TwistStamped, stamped with their time "
        "from the plan start (Time), in the base frame: add T0 to each stamp when publishing "
        "(Jazzy's diff_drive_controller drops a command whose stamp is older than its "
        "cmd_vel_timeout, and these stamps count from the epoch)")
    base_command_rate_hz: float = Field(
        description="the stream's tick rate (Hz): publish each entry at T0 + time_from_start and "
        "re-publish the command in force at this rate, on the same grid (a 0.5 s cmd_vel_timeout "
        "then never fires mid-plan; a driver ticking between the grid's instants runs the base "
        "late by that phase)")
    base_command_ramp: BaseCommandRamp = Field(
        description="the driver's acceleration limits the stream is shaped for")
    base_command_timeout_s: float = Field(
        description="diff_drive_controller's default cmd_vel_timeout the rate is chosen for")
    base_frame_id: str = Field(description="the frame cmd_vel is expressed in")
    world_frame_id: str = Field(description="the frame of every pose and path")
    frames: RosFrames
    base_path: NavPath = Field(description="nav_msgs/Path: planned base poses on the floor")
    tool_path: NavPath = Field(description="nav_msgs/Path: achieved end-effector poses")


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


class AttemptInfo(BaseModel):
    """One solve of the planner: which strategy, how it ended, what it cost."""

    strategy: str = Field(description="warm, coarse_to_fine, coarse_repair, follow, line, "
                          "park, follow_tool_yaw, last_resort_coarse, last_resort_open, "
                          "last_resort_no_singularity, last_resort_ramps, spread_steps, "
                          "between_samples, knots or singularity_margins")
    status: str
    iterations: int
    seconds: float = Field(description="initial guess and solve (s)")
    n_samples: int = Field(description="samples it planned (fewer on a coarse level)")
    ipopt_s: float = Field(0.0, description="of its seconds, those inside Ipopt (its "
                           "iterations with the function evaluations)")


class SolverInfo(BaseModel):
    iterations: int
    ipopt_status: str
    build_time_s: float = Field(description="one-time NLP build (0 when the cached one was used)")
    solve_time_s: float = Field(description="the rest of the plan: initial guess plus solve")
    guess_time_s: float = Field(description="the initial guess (part of solve_time_s)")
    objective: float | None = None
    attempts: list[AttemptInfo] = Field(default_factory=list,
                                        description="each solve tried, in order")


class DiagnosticOut(BaseModel):
    kind: str
    message: str
    t_s: list[float] = Field(description="time stamps where it happens (s)")
    value: float | None = Field(None, description="the worst value (m, deg, rad/s, ...)")
    limit: float | None = None


class PlanResponse(BaseModel):
    """A plan: arrays have one row per time stamp of ``times``: the request's (with each lap's,
    a run-up's and a run-out's), samples inserted on its interpolant where the plan would
    stray between the request's (``inserted_samples``), and free knots where its
    accelerations would chatter (``knot_samples``)."""

    status: str = Field(description="'solved' or 'solved_acceptable'")
    message: str
    robot: str
    joint_names: list[str]
    times: list[float]
    inserted_samples: list[int] = Field(
        default_factory=list, description="indices into times of the samples inserted on "
        "the request's interpolant (linear positions, slerp orientations) where a plan of its "
        "samples alone strayed beyond twice the tolerances between them (tracking."
        "between_samples 'auto'); tracked like the request's own; empty when none")
    knot_samples: list[int] = Field(
        default_factory=list, description="indices into times of the free knots: midpoints "
        "of intervals where a plan's held accelerations flipped sign interval after interval "
        "(chatter), inserted so that they may change there too (tracking.knots 'auto'); on "
        "the request's interpolant, not tracked (measured between samples like the rest); "
        "empty when none")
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
