#!/usr/bin/python3
"""mmplan's ROS 1 executor: plan from the robot's current state, then run arm and base together.

    /usr/bin/python3 ros/mmplan_executor.py _url:=http://127.0.0.1:8000 _request:=job.json

1. waits (at most 5 s each) for one sensor_msgs/JointState on /joint_states and one
   nav_msgs/Odometry on /odom and puts the six UR joints (by name) into the request's
   ``start.joints`` and the odometry pose (x, y, yaw) into ``start.base``;
2. POSTs the request to ``~url`` + /plan (stdlib HTTP);
3. picks a common start T0 = now + ``~start_delay``, sends the FollowJointTrajectory goal
   stamped T0 (with the UR driver's tolerances unless the answer has its own) and from T0
   publishes geometry_msgs/Twist on ``~cmd_vel`` at ``~rate`` Hz, each time the latest base
   command whose time_from_start <= now - T0 (and at each command's own time), then a zero
   Twist (the answer's ``ros.base_commands`` is a stream on the 50 Hz grid from T0, shaped
   for the base driver's acceleration ramps: keep ``~rate`` at 50); the planned base path goes
   out once, latched, as nav_msgs/Path on ``~planned_path``;
4. stops the base (zero Twist) at once when the goal is rejected, aborted or preempted.

Exit codes: 0 the arm's goal succeeded (after the zero Twist); 1 the goal was rejected,
aborted, preempted or never finished; 2 the planner answered other than 200; 3 no robot state,
no action server or an unreadable request.

Private parameters: ``~url``, ``~request`` (a plan request file, JSON), ``~arm_action``
(default /scaled_pos_joint_traj_controller/follow_joint_trajectory), ``~cmd_vel`` (/cmd_vel),
``~planned_path`` (/mmplan/planned_path), ``~rate`` (Hz, 50), ``~start_delay`` (s, 0.5),
``~joint_prefix`` (tf_prefix of the UR driver, ""), ``~frame_id`` (world frame of the path
when the answer names none: "odom"), ``~plan_out`` (a file to keep the planner's answer in),
``~speed_scaling`` (the UR driver's speed scaling factor, std_msgs/Float64 0-1,
/speed_scaling_factor; "" not to watch it: under 1 the node does not start, or stops the base
and cancels the goal).

This file imports nothing of the mmplan project and nothing outside the Debian ROS 1 packages
but control_msgs, which Debian lacks: it is taken from the installed ROS, else from
``ros/build`` (``/usr/bin/python3 ros/gen_control_msgs.py`` writes it there, and this node runs
that itself when it is missing). The functions above ``class Executor`` are the node's logic
without ROS (tested by tests/ros/test_executor_core.py); the class is the rospy shell.
"""

from __future__ import annotations

import bisect
import copy
import json
import math
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
import warnings
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
UR_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
             "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
# The UR driver's own trajectory controller constraints (ur_robot_driver's
# config/ur5e_controllers.yaml: trajectory 0.2 rad, goal 0.1 rad, goal_time 0.6 s).
UR_PATH_TOLERANCE_RAD = 0.2
UR_GOAL_TOLERANCE_RAD = 0.1
UR_GOAL_TIME_TOLERANCE_S = 0.6
STATE_TIMEOUT_S = 5.0
# The UR's speed scaling (pendant slider, safety modes) under this: the scaled trajectory
# controller slows the arm, while cmd_vel runs on the plan's clock: the two would drift apart.
SPEED_SCALING_MIN = 0.999
RESULT_SLACK_S = 5.0    # how long past its end (and goal time tolerance) a goal may take
REST_SPEED_TOL = 1e-6   # a speed (rad/s, m/s) at or under this is at rest
EXIT_SUCCEEDED, EXIT_ARM_FAILED, EXIT_PLAN_FAILED, EXIT_NO_ROBOT = 0, 1, 2, 3


class ExecutorError(Exception):
    """A failure that ends the node with ``exit_code`` and a logged message."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


# ------------------------------------------------------------------- the logic, without ROS


def seconds(duration: dict[str, int]) -> float:
    """A builtin_interfaces Duration/Time as JSON ({sec, nanosec}) in seconds."""
    return duration["sec"] + duration["nanosec"] * 1e-9


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad, about z) of an orientation quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def arm_positions_by_name(names: list[str], positions: list[float],
                          joint_prefix: str = "") -> list[float]:
    """The six UR joint angles (rad, in UR order) out of a JointState's names and positions."""
    if len(names) != len(positions):
        raise ExecutorError(f"/joint_states has {len(names)} names, {len(positions)} positions",
                            EXIT_NO_ROBOT)
    by_name = dict(zip(names, positions, strict=True))
    missing = [joint_prefix + j for j in UR_JOINTS if joint_prefix + j not in by_name]
    if missing:
        raise ExecutorError(f"/joint_states has no {', '.join(missing)} (names: {names})",
                            EXIT_NO_ROBOT)
    return [float(by_name[joint_prefix + j]) for j in UR_JOINTS]


def fill_start(request: dict[str, Any], q_rad: list[float],
               base_pose_world: tuple[float, float, float]) -> dict[str, Any]:
    """A copy of the plan request starting at the robot's joints and odometry pose (x, y, yaw)."""
    filled = copy.deepcopy(request)
    filled["start"] = {**(filled.get("start") or {}), "joints": list(q_rad),
                       "base": [float(v) for v in base_pose_world]}
    return filled


def _joint_tolerances(names: list[str], position_rad: float) -> list[dict[str, Any]]:
    return [{"name": n, "position": position_rad, "velocity": 0.0, "acceleration": 0.0}
            for n in names]


def goal_from_plan(plan: dict[str, Any], joint_prefix: str = "") -> dict[str, Any]:
    """The FollowJointTrajectory goal (JSON layout of the ROS message) of a plan answer.

    Prefers the answer's own ``ros.follow_joint_trajectory_goal``; otherwise the trajectory
    ``ros.joint_trajectory`` with the UR driver's tolerances. Joint names get ``joint_prefix``
    unless they already carry it."""
    ros = plan["ros"]
    goal = copy.deepcopy(ros.get("follow_joint_trajectory_goal") or
                         {"trajectory": ros["joint_trajectory"]})

    def prefixed(name: str) -> str:
        return name if name.startswith(joint_prefix) else joint_prefix + name

    names = [prefixed(n) for n in goal["trajectory"]["joint_names"]]
    goal["trajectory"]["joint_names"] = names
    for field in ("path_tolerance", "goal_tolerance"):   # the answer's own tolerances too
        for tol in goal.get(field) or []:
            tol["name"] = prefixed(tol["name"])
    if not goal.get("path_tolerance"):
        goal["path_tolerance"] = _joint_tolerances(names, UR_PATH_TOLERANCE_RAD)
    if not goal.get("goal_tolerance"):
        goal["goal_tolerance"] = _joint_tolerances(names, UR_GOAL_TOLERANCE_RAD)
    if not goal.get("goal_time_tolerance"):
        ns = round(UR_GOAL_TIME_TOLERANCE_S * 1e9)
        goal["goal_time_tolerance"] = {"sec": ns // 10**9, "nanosec": ns % 10**9}
    return goal


class BaseSchedule:
    """The base's timed commands: (v m/s, omega rad/s) to hold from each time_from_start on."""

    def __init__(self, base_commands: list[dict[str, Any]]) -> None:
        if not base_commands:
            raise ExecutorError("the plan has no base commands", EXIT_PLAN_FAILED)
        self.t_s = [seconds(c["time_from_start"]) for c in base_commands]
        self.v_omega = [(float(c["twist"]["linear"]["x"]), float(c["twist"]["angular"]["z"]))
                        for c in base_commands]

    @property
    def end_s(self) -> float:
        """Time (s after T0) of the last command; a zero Twist follows it."""
        return self.t_s[-1]

    def command_at(self, elapsed_s: float) -> tuple[float, float]:
        """The latest command with time_from_start <= elapsed_s; zero before the first."""
        k = bisect.bisect_right(self.t_s, elapsed_s) - 1
        return self.v_omega[k] if k >= 0 else (0.0, 0.0)

    def tick_times(self, rate_hz: float) -> list[float]:
        """Publication times (s after T0): every 1/rate_hz from 0 through the last command,
        and each command's own time, so that a command goes out when it is due, not up to a
        period later (and the last one, off the grid, at all)."""
        count = int(math.floor(self.end_s * rate_hz + 1e-9)) + 1
        own = set(self.t_s)
        # the answer's stream lies on this grid: a grid instant within a nanosecond of a
        # command's own time is that time (one publication, not two)
        taken = {round(t, 9) for t in own}
        return sorted(own | {g for g in (k / rate_hz for k in range(count))
                             if round(g, 9) not in taken})


def result_wait_s(goal: dict[str, Any], schedule: BaseSchedule) -> float:
    """Seconds after T0 by which the arm's goal must have ended: its last point's
    time_from_start or the base stream's last command, whichever is later (a base that
    stands still before the arm's end sends its last command early), plus the goal's time
    tolerance and RESULT_SLACK_S."""
    points = goal["trajectory"]["points"]
    arm_end_s = seconds(points[-1]["time_from_start"]) if points else 0.0
    return max(arm_end_s, schedule.end_s) + seconds(goal["goal_time_tolerance"]) + \
        RESULT_SLACK_S


def moving_ends(plan: dict[str, Any], speed_tol: float = REST_SPEED_TOL) -> list[str]:
    """What moves at the plan's first or last point (joint speed rad/s, base command m/s and
    rad/s): a robot standing at rest cannot follow a first point that moves, and ROS 2's
    trajectory controller refuses a last one that does."""
    points = plan["ros"]["joint_trajectory"]["points"]
    commands = plan["ros"]["base_commands"]
    out = []
    for end, point, command in (("first", points[0], commands[0]),
                                ("last", points[-1], commands[-1])):
        joint_speed = max((abs(v) for v in point.get("velocities") or []), default=0.0)
        twist = command["twist"]
        base_speed = max(abs(twist["linear"]["x"]), abs(twist["angular"]["z"]))
        if end == "last":
            base_speed = 0.0   # the node sends a zero Twist after the stream in any case
        if joint_speed > speed_tol or base_speed > speed_tol:
            out.append(f"the {end} point moves (joints up to {joint_speed:.3g} rad/s, base "
                       f"command {base_speed:.3g})")
    return out


def speed_scaling_problem(factor: float | None) -> str:
    """Why the arm cannot run in step with the base at the UR's speed scaling ``factor``
    (0-1, None when nothing reports it), or ''."""
    if factor is None or factor >= SPEED_SCALING_MIN:
        return ""
    return (f"the UR's speed scaling is {factor:.3g} (the pendant's speed slider or a safety "
            "mode): the scaled controller slows the arm while cmd_vel keeps the plan's clock; "
            "set the slider to 100 %")


def planned_base_path(plan: dict[str, Any]) -> list[tuple[float, float, float, float]]:
    """(t s after T0, x m, y m, yaw rad) of the planned base pose at each sample, world frame."""
    t0 = plan["times"][0]
    return [(t - t0, float(p[0]), float(p[1]), float(p[2]))
            for t, p in zip(plan["times"], plan["base"]["poses"], strict=True)]


def world_frame(plan: dict[str, Any], default: str) -> str:
    """The world frame the answer names for its poses (a later answer field), else default."""
    ros = plan.get("ros", {})
    return ros.get("world_frame_id") or ros.get("frame_id") or default


def post_plan(url: str, request: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """POST the request to url + /plan; the answer on 200, else ExecutorError(exit 2)."""
    body = json.dumps(request).encode()
    req = urllib.request.Request(url.rstrip("/") + "/plan", data=body, method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=timeout_s) as resp:
            return json.loads(resp.read())
    except urllib.error.HTTPError as exc:
        raise ExecutorError(f"POST /plan -> HTTP {exc.code}: {_error_message(exc.read())}",
                            EXIT_PLAN_FAILED) from exc
    except (urllib.error.URLError, OSError, ValueError) as exc:
        raise ExecutorError(f"POST /plan failed: {exc}", EXIT_PLAN_FAILED) from exc


def _error_message(body: bytes) -> str:
    try:
        answer = json.loads(body)
        return f"{answer.get('status')}: {answer.get('message') or answer.get('detail')}"
    except ValueError:
        return body[:500].decode(errors="replace")


def load_request(path: str) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ExecutorError(f"cannot read the plan request {path!r}: {exc}", EXIT_NO_ROBOT) \
            from exc


def import_control_msgs() -> Any:
    """control_msgs.msg: installed, else ros/build, else generated into ros/build now."""
    try:
        import control_msgs.msg as msgs
        return msgs
    except ImportError:
        pass
    build = HERE / "build"
    if not (build / "control_msgs" / "msg" / "__init__.py").exists():
        subprocess.run([sys.executable, str(HERE / "gen_control_msgs.py"), str(build)],
                       check=True, capture_output=True)
    sys.path.insert(0, str(build))
    import control_msgs.msg as msgs
    return msgs


# ------------------------------------------------------------------------ the rospy shell


class Executor:
    """The node: ROS parameters, robot state, the arm's action and the base's cmd_vel."""

    def __init__(self) -> None:
        import actionlib
        import rospy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Path as PathMsg

        self.rospy, self.actionlib = rospy, actionlib
        self.control_msgs = import_control_msgs()
        self.Twist = Twist
        p = rospy.get_param
        self.url = p("~url", "http://127.0.0.1:8000")
        self.request_path = p("~request", "")
        self.plan_out = p("~plan_out", "")
        self.rate_hz = float(p("~rate", 50.0))
        self.start_delay_s = float(p("~start_delay", 0.5))
        self.joint_prefix = p("~joint_prefix", "")
        self.frame_default = p("~frame_id", "odom")
        self.arm_action = p("~arm_action", "/scaled_pos_joint_traj_controller/"
                            "follow_joint_trajectory")
        # publishers first: subscribers connect while the node waits for state and a plan.
        # cmd_vel publishes synchronously (queue_size=None): a Twist is on the wire when
        # publish() returns, so the last zero Twist is never lost in a queue at exit.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # rospy's nudge towards an asynchronous queue
            self.cmd_vel = rospy.Publisher(p("~cmd_vel", "/cmd_vel"), Twist, queue_size=None,
                                           tcp_nodelay=True)
        self.path_pub = rospy.Publisher(p("~planned_path", "/mmplan/planned_path"), PathMsg,
                                        queue_size=1, latch=True)
        self.arm = actionlib.SimpleActionClient(self.arm_action,
                                                self.control_msgs.FollowJointTrajectoryAction)
        self.speed_scaling: float | None = None   # the latest factor the UR driver published
        self.scaling_topic = p("~speed_scaling", "/speed_scaling_factor")
        if self.scaling_topic:
            from std_msgs.msg import Float64
            rospy.Subscriber(self.scaling_topic, Float64, self._on_speed_scaling, queue_size=1)
        # Once the shutdown hook has stopped the base, no command may move it again (the hook
        # runs in rospy's thread while the main loop may be about to publish one).
        self.publish_lock = threading.Lock()
        self.stopping = False
        self.done = threading.Event()
        self.final_state: int | None = None
        self.goal_sent = self.finished = False
        # Ctrl-C (or rosnode kill) shuts rospy down and closes its topics: the zero Twist and
        # the goal's cancel must go out before that, from a client hook (rospy runs those
        # first; its own pre-shutdown hooks already unregister the topics).
        rospy.on_shutdown(self._on_shutdown)

    def run(self) -> int:
        """Plan from the robot's state and execute; the exit code."""
        try:
            return self._run()
        finally:
            self.finished = True

    def _run(self) -> int:
        request = load_request(self.request_path)
        if not self.arm.wait_for_server(self.rospy.Duration(STATE_TIMEOUT_S)):
            raise ExecutorError(f"no action server on {self.arm_action}", EXIT_NO_ROBOT)
        request = fill_start(request, *self.robot_state())
        self.rospy.loginfo("mmplan_executor: POST %s/plan", self.url)
        budget_s = float(request.get("max_solve_time_s") or 120.0)
        plan = post_plan(self.url, request, timeout_s=budget_s + 60.0)
        if self.plan_out:
            Path(self.plan_out).write_text(json.dumps(plan))
        if self.rospy.is_shutdown():   # interrupted while the service planned: nothing runs
            raise ExecutorError("shut down while planning: nothing sent", EXIT_ARM_FAILED)
        schedule = BaseSchedule(plan["ros"]["base_commands"])
        for what in moving_ends(plan):
            self.rospy.logwarn("mmplan_executor: %s; plan from rest to rest with the request's "
                               "approach_s and end_at_rest", what)
        scaled = speed_scaling_problem(self.speed_scaling)
        if scaled:
            raise ExecutorError(scaled, EXIT_ARM_FAILED)
        if self.scaling_topic and self.speed_scaling is None:
            self.rospy.loginfo("mmplan_executor: nothing on %s: the UR's speed scaling is not "
                               "watched", self.scaling_topic)
        self.wait_for_base_subscriber()
        t0 = self.rospy.Time.now() + self.rospy.Duration(self.start_delay_s)
        self.publish_path(plan, t0)
        goal = goal_from_plan(plan, self.joint_prefix)
        self.send_goal(goal, t0)
        return self.drive_base(schedule, t0, result_wait_s(goal, schedule))

    def robot_state(self) -> tuple[list[float], tuple[float, float, float]]:
        """(six UR joint angles rad, odometry pose x, y, yaw) from one message of each."""
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        js = self._wait("/joint_states", JointState)
        odom = self._wait("/odom", Odometry)
        q = arm_positions_by_name(list(js.name), list(js.position), self.joint_prefix)
        pose = odom.pose.pose
        o = pose.orientation
        return q, (pose.position.x, pose.position.y, yaw_from_quaternion(o.x, o.y, o.z, o.w))

    def _wait(self, topic: str, msg_type: type) -> Any:
        try:
            return self.rospy.wait_for_message(topic, msg_type, timeout=STATE_TIMEOUT_S)
        except self.rospy.ROSException as exc:
            raise ExecutorError(f"no {msg_type._type} on {topic} within {STATE_TIMEOUT_S} s",
                                EXIT_NO_ROBOT) from exc

    def wait_for_base_subscriber(self) -> None:
        """Wait (at most STATE_TIMEOUT_S) until the base's driver listens on cmd_vel."""
        end = time.monotonic() + STATE_TIMEOUT_S
        while (self.cmd_vel.get_num_connections() == 0 and time.monotonic() < end
               and not self.rospy.is_shutdown()):
            time.sleep(0.01)
        if self.cmd_vel.get_num_connections() == 0:
            self.rospy.logwarn("mmplan_executor: nothing listens on %s: the base will not move",
                               self.cmd_vel.resolved_name)

    def publish_path(self, plan: dict[str, Any], t0: Any) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path as PathMsg

        msg = PathMsg()
        msg.header.stamp, msg.header.frame_id = t0, world_frame(plan, self.frame_default)
        for t_s, x, y, yaw in planned_base_path(plan):
            ps = PoseStamped()
            ps.header.stamp = t0 + self.rospy.Duration(t_s)
            ps.header.frame_id = msg.header.frame_id
            ps.pose.position.x, ps.pose.position.y = x, y
            ps.pose.orientation.z, ps.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            msg.poses.append(ps)
        self.path_pub.publish(msg)

    def send_goal(self, goal_json: dict[str, Any], t0: Any) -> None:
        goal = self.control_msgs.FollowJointTrajectoryGoal()
        self._fill_goal(goal, goal_json)
        goal.trajectory.header.stamp = t0
        self.goal_sent = True
        self.arm.send_goal(goal, done_cb=self._on_done)

    def _fill_goal(self, goal: Any, goal_json: dict[str, Any]) -> None:
        from trajectory_msgs.msg import JointTrajectoryPoint

        Duration, cm = self.rospy.Duration, self.control_msgs
        traj = goal_json["trajectory"]
        goal.trajectory.joint_names = list(traj["joint_names"])
        for p in traj["points"]:
            goal.trajectory.points.append(JointTrajectoryPoint(
                positions=p["positions"], velocities=p.get("velocities") or [],
                accelerations=p.get("accelerations") or [], effort=p.get("effort") or [],
                time_from_start=Duration(p["time_from_start"]["sec"],
                                         p["time_from_start"]["nanosec"])))
        for field in ("path_tolerance", "goal_tolerance"):
            setattr(goal, field, [cm.JointTolerance(**tol) for tol in goal_json[field]])
        gtt = goal_json["goal_time_tolerance"]
        goal.goal_time_tolerance = Duration(gtt["sec"], gtt["nanosec"])

    def _on_speed_scaling(self, msg: Any) -> None:
        self.speed_scaling = float(msg.data)

    def _on_done(self, state: int, result: Any) -> None:
        self.final_state = state
        self.done.set()

    def _on_shutdown(self) -> None:
        """Before rospy closes its topics, unless run() is over: stop the base and cancel a
        goal still running."""
        if self.finished:
            return
        running = self.goal_sent and not self.done.is_set()
        if running:
            self.arm.cancel_goal()
        with self.publish_lock:
            self.stopping = True
            self._send(0.0, 0.0)
        self.rospy.logerr("mmplan_executor: base stopped%s: shut down",
                          ", the arm's goal cancelled" if running else "")

    def drive_base(self, schedule: BaseSchedule, t0: Any, wait_s: float) -> int:
        """Publish the schedule from T0 on, a zero Twist after it; the exit code once the
        arm's goal ended (at most ``wait_s`` after T0)."""
        for tick_s in schedule.tick_times(self.rate_hz):
            if not self._sleep_until(t0, tick_s):
                return self._stop(f"the arm's goal ended in state {self.final_state}")
            if self.rospy.is_shutdown():
                return self._stop("shut down")
            scaled = speed_scaling_problem(self.speed_scaling)
            if scaled:
                self.arm.cancel_goal()
                return self._stop(f"the arm's goal cancelled: {scaled}")
            v, omega = schedule.command_at((self.rospy.Time.now() - t0).to_sec())
            self._publish(v, omega)
        self._publish(0.0, 0.0)
        return self._await_result(t0, wait_s)

    def _sleep_until(self, t0: Any, tick_s: float) -> bool:
        """Wait until T0 + tick_s; False at once when the arm's goal ends other than succeeded."""
        wait_s = (t0 - self.rospy.Time.now()).to_sec() + tick_s
        if not self.done.is_set():
            self.done.wait(max(0.0, wait_s))
        if self.done.is_set() and self.final_state != self._goal_status().SUCCEEDED:
            return False
        remaining_s = (t0 - self.rospy.Time.now()).to_sec() + tick_s
        if remaining_s > 0:  # the goal succeeded early: the base still runs its schedule
            self.rospy.sleep(remaining_s)
        return True

    def _await_result(self, t0: Any, wait_s: float) -> int:
        """Wait for the goal's end (at most ``wait_s`` after T0), watching the speed scaling:
        an arm that outlasts the base's stream still runs."""
        GoalStatus = self._goal_status()
        while not self.done.is_set() and not self.rospy.is_shutdown():
            left_s = (t0 - self.rospy.Time.now()).to_sec() + wait_s
            scaled = speed_scaling_problem(self.speed_scaling)
            if left_s <= 0 or scaled:
                if scaled:
                    self.arm.cancel_goal()
                    return self._stop(f"the arm's goal cancelled: {scaled}")
                break
            self.done.wait(min(left_s, 0.05))
        if self.final_state == GoalStatus.SUCCEEDED:
            self.rospy.loginfo("mmplan_executor: the plan ran to its end")
            return EXIT_SUCCEEDED
        self.arm.cancel_goal()
        return self._stop(f"the arm's goal did not succeed (state {self.final_state})")

    def _stop(self, why: str) -> int:
        self._publish(0.0, 0.0)
        self.rospy.logerr("mmplan_executor: base stopped: %s", why)
        return EXIT_ARM_FAILED

    def _publish(self, v_m_s: float, omega_rad_s: float) -> None:
        """A command on cmd_vel; none but a zero once the shutdown hook stopped the base."""
        with self.publish_lock:
            if not self.stopping or (v_m_s == 0.0 and omega_rad_s == 0.0):
                self._send(v_m_s, omega_rad_s)

    def _send(self, v_m_s: float, omega_rad_s: float) -> None:
        msg = self.Twist()
        msg.linear.x, msg.angular.z = v_m_s, omega_rad_s
        self.cmd_vel.publish(msg)

    @staticmethod
    def _goal_status() -> Any:
        from actionlib_msgs.msg import GoalStatus
        return GoalStatus


def main() -> int:
    import rospy

    rospy.init_node("mmplan_executor")
    try:
        code = Executor().run()
    except ExecutorError as exc:
        rospy.logerr("mmplan_executor: %s", exc)
        code = exc.exit_code
    except rospy.ROSInterruptException:   # shut down while sleeping: already stopped
        code = EXIT_ARM_FAILED
    rospy.signal_shutdown("done")
    return code


if __name__ == "__main__":
    sys.exit(main())
