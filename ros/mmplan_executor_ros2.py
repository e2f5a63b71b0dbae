#!/usr/bin/python3
"""The ROS 2 (rclpy) twin of mmplan_executor.py. UNTESTED HERE: this machine has no ROS 2.

    python3 ros/mmplan_executor_ros2.py --ros-args -p url:=http://127.0.0.1:8000 \\
        -p request:=job.json [-p stamped:=true]

The same steps, exit codes and logic as the ROS 1 node (the functions it imports from
mmplan_executor.py are the tested core: filling the start, the goal and its tolerances, which
base command is due when). Parameters: ``url``, ``request``, ``arm_action`` (default
/scaled_joint_trajectory_controller/follow_joint_trajectory), ``cmd_vel`` (/cmd_vel),
``stamped`` (publish geometry_msgs/TwistStamped, as Jazzy's diff_drive_controller wants;
false), ``base_frame`` (the TwistStamped's frame, base_footprint), ``planned_path``
(/mmplan/planned_path, transient local), ``rate`` (50 Hz), ``start_delay`` (0.5 s),
``joint_prefix`` (""), ``frame_id`` (odom), ``speed_scaling`` (the UR driver's speed scaling,
std_msgs/Float64 in percent, /speed_scaling_state_broadcaster/speed_scaling; "" not to
watch it). Ctrl-C is the node's own (rclpy's signal handler is off): it stops the base and
cancels the arm's goal before rclpy shuts down.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mmplan_executor import (  # noqa: E402 - the tested core, beside this file
    EXIT_ARM_FAILED,
    EXIT_NO_ROBOT,
    EXIT_SUCCEEDED,
    STATE_TIMEOUT_S,
    BaseSchedule,
    ExecutorError,
    arm_positions_by_name,
    fill_start,
    goal_from_plan,
    load_request,
    moving_ends,
    planned_base_path,
    post_plan,
    result_wait_s,
    speed_scaling_problem,
    world_frame,
    yaw_from_quaternion,
)

_NS = 1_000_000_000


class Ros2Executor:
    """The rclpy shell: parameters, robot state, the arm's action and the base's cmd_vel."""

    def __init__(self, node: Any) -> None:
        from control_msgs.action import FollowJointTrajectory
        from geometry_msgs.msg import Twist, TwistStamped
        from nav_msgs.msg import Path as PathMsg
        from rclpy.action import ActionClient
        from rclpy.qos import DurabilityPolicy, QoSProfile

        self.node = node
        defaults = {"url": "http://127.0.0.1:8000", "request": "", "cmd_vel": "/cmd_vel",
                    "arm_action": "/scaled_joint_trajectory_controller/follow_joint_trajectory",
                    "stamped": False, "base_frame": "base_footprint", "rate": 50.0,
                    "planned_path": "/mmplan/planned_path", "start_delay": 0.5,
                    "joint_prefix": "", "frame_id": "odom",
                    "speed_scaling": "/speed_scaling_state_broadcaster/speed_scaling"}
        self.p = {k: node.declare_parameter(k, v).value for k, v in defaults.items()}
        msg_type = TwistStamped if self.p["stamped"] else Twist
        self.cmd_vel = node.create_publisher(msg_type, self.p["cmd_vel"], 10)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.path_pub = node.create_publisher(PathMsg, self.p["planned_path"], latched)
        self.arm = ActionClient(node, FollowJointTrajectory, self.p["arm_action"])
        self.result_future: Any = None
        self.goal_future: Any = None
        self.speed_scaling: float | None = None   # the latest factor the UR driver published
        if self.p["speed_scaling"]:
            from std_msgs.msg import Float64
            node.create_subscription(Float64, self.p["speed_scaling"], self._on_speed_scaling,
                                     10)

    def _on_speed_scaling(self, msg: Any) -> None:
        # The UR ROS 2 driver's broadcaster publishes percent (ROS 1's factor is 0-1).
        self.speed_scaling = float(msg.data) / 100.0

    # ------------------------------------------------------------------------- the steps

    def run(self) -> int:
        import rclpy

        request = load_request(self.p["request"])
        if not self.arm.wait_for_server(timeout_sec=STATE_TIMEOUT_S):
            raise ExecutorError(f"no action server on {self.p['arm_action']}", EXIT_NO_ROBOT)
        request = fill_start(request, *self.robot_state())
        plan = post_plan(self.p["url"], request,
                         timeout_s=float(request.get("max_solve_time_s") or 120.0) + 60.0)
        schedule = BaseSchedule(plan["ros"]["base_commands"])
        for what in moving_ends(plan):   # Jazzy's controller refuses a last point that moves
            self.node.get_logger().warning(
                f"mmplan_executor: {what}; plan from rest to rest with the request's "
                "approach_s and end_at_rest")
        scaled = speed_scaling_problem(self.speed_scaling)
        if scaled:
            raise ExecutorError(scaled, EXIT_ARM_FAILED)
        t0_ns = self.node.get_clock().now().nanoseconds + round(self.p["start_delay"] * _NS)
        self.publish_path(plan, t0_ns)
        goal = goal_from_plan(plan, self.p["joint_prefix"])
        self.goal_future = self.arm.send_goal_async(self.goal_msg(goal, t0_ns))
        try:
            code = self.drive_base(schedule, t0_ns, result_wait_s(goal, schedule))
        except KeyboardInterrupt:   # Ctrl-C: stop the base, cancel the arm's goal
            self._cancel_goal()
            code = self._stop("interrupted, the arm's goal cancelled")
        rclpy.spin_once(self.node, timeout_sec=0.05)   # let the last zero Twist go out
        return code

    def _cancel_goal(self) -> None:
        if self.goal_future is not None and self.goal_future.done():
            handle = self.goal_future.result()
            if handle.accepted:
                handle.cancel_goal_async()

    def robot_state(self) -> tuple[list[float], tuple[float, float, float]]:
        from nav_msgs.msg import Odometry
        from rclpy.wait_for_message import wait_for_message
        from sensor_msgs.msg import JointState

        got = {}
        for topic, msg_type in (("/joint_states", JointState), ("/odom", Odometry)):
            ok, msg = wait_for_message(msg_type, self.node, topic, time_to_wait=STATE_TIMEOUT_S)
            if not ok:
                raise ExecutorError(f"no message on {topic} within {STATE_TIMEOUT_S} s",
                                    EXIT_NO_ROBOT)
            got[topic] = msg
        js, pose = got["/joint_states"], got["/odom"].pose.pose
        q = arm_positions_by_name(list(js.name), list(js.position), self.p["joint_prefix"])
        o = pose.orientation
        return q, (pose.position.x, pose.position.y, yaw_from_quaternion(o.x, o.y, o.z, o.w))

    def publish_path(self, plan: dict[str, Any], t0_ns: int) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path as PathMsg

        msg = PathMsg()
        msg.header.frame_id = world_frame(plan, self.p["frame_id"])
        msg.header.stamp = _time_msg(t0_ns)
        for t_s, x, y, yaw in planned_base_path(plan):
            ps = PoseStamped()
            ps.header.frame_id, ps.header.stamp = msg.header.frame_id, _time_msg(
                t0_ns + round(t_s * _NS))
            ps.pose.position.x, ps.pose.position.y = x, y
            ps.pose.orientation.z, ps.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            msg.poses.append(ps)
        self.path_pub.publish(msg)

    def goal_msg(self, g: dict[str, Any], t0_ns: int) -> Any:
        from builtin_interfaces.msg import Duration
        from control_msgs.action import FollowJointTrajectory
        from control_msgs.msg import JointTolerance
        from trajectory_msgs.msg import JointTrajectoryPoint

        goal = FollowJointTrajectory.Goal()
        goal.trajectory.header.stamp = _time_msg(t0_ns)
        goal.trajectory.joint_names = list(g["trajectory"]["joint_names"])
        for p in g["trajectory"]["points"]:
            goal.trajectory.points.append(JointTrajectoryPoint(
                positions=p["positions"], velocities=p.get("velocities") or [],
                accelerations=p.get("accelerations") or [], effort=p.get("effort") or [],
                time_from_start=Duration(**p["time_from_start"])))
        goal.path_tolerance = [JointTolerance(**t) for t in g["path_tolerance"]]
        goal.goal_tolerance = [JointTolerance(**t) for t in g["goal_tolerance"]]
        goal.goal_time_tolerance = Duration(**g["goal_time_tolerance"])
        return goal

    # --------------------------------------------------------------------- the base loop

    def drive_base(self, schedule: BaseSchedule, t0_ns: int, wait_s: float) -> int:
        """Publish the schedule from T0 on, a zero Twist after it; the exit code once the
        arm's goal ended (at most ``wait_s`` after T0)."""
        for tick_s in schedule.tick_times(float(self.p["rate"])):
            failure = self._spin_until(t0_ns + round(tick_s * _NS))
            if failure:
                return self._stop(failure)
            scaled = speed_scaling_problem(self.speed_scaling)
            if scaled:
                self._cancel_goal()
                return self._stop(f"the arm's goal cancelled: {scaled}")
            now_ns = self.node.get_clock().now().nanoseconds
            self._publish(*schedule.command_at((now_ns - t0_ns) / _NS))
        self._publish(0.0, 0.0)
        end_ns = t0_ns + round(wait_s * _NS)
        failure = self._spin_until(end_ns, until_result=True)
        if failure or not self._succeeded():
            self._cancel_goal()
            return self._stop(failure or "the arm's goal did not finish in time")
        self.node.get_logger().info("mmplan_executor: the plan ran to its end")
        return EXIT_SUCCEEDED

    def _spin_until(self, t_ns: int, until_result: bool = False) -> str:
        """Spin (serving the action's answers) until t_ns; a failure's description or ''."""
        import rclpy

        while True:
            failure = self._failure()
            remaining_s = (t_ns - self.node.get_clock().now().nanoseconds) / _NS
            if failure or remaining_s <= 0 or (until_result and self._succeeded()):
                return failure
            rclpy.spin_once(self.node, timeout_sec=min(remaining_s, 0.005))

    def _failure(self) -> str:
        from action_msgs.msg import GoalStatus

        if self.goal_future is not None and self.goal_future.done():
            handle = self.goal_future.result()
            if not handle.accepted:
                return "the arm's goal was rejected"
            if self.result_future is None:
                self.result_future = handle.get_result_async()
        if self.result_future is not None and self.result_future.done():
            status = self.result_future.result().status
            if status != GoalStatus.STATUS_SUCCEEDED:
                return f"the arm's goal ended in status {status}"
        return ""

    def _succeeded(self) -> bool:
        from action_msgs.msg import GoalStatus

        return (self.result_future is not None and self.result_future.done()
                and self.result_future.result().status == GoalStatus.STATUS_SUCCEEDED)

    def _stop(self, why: str) -> int:
        self._publish(0.0, 0.0)
        self.node.get_logger().error(f"mmplan_executor: base stopped: {why}")
        return EXIT_ARM_FAILED

    def _publish(self, v_m_s: float, omega_rad_s: float) -> None:
        from geometry_msgs.msg import Twist, TwistStamped

        twist = Twist()
        twist.linear.x, twist.angular.z = float(v_m_s), float(omega_rad_s)
        if not self.p["stamped"]:
            self.cmd_vel.publish(twist)
            return
        msg = TwistStamped(twist=twist)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = self.p["base_frame"]
        self.cmd_vel.publish(msg)


def _time_msg(t_ns: int) -> Any:
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // _NS, nanosec=t_ns % _NS)


def main() -> int:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    # rclpy's own SIGINT handler would shut the context down before KeyboardInterrupt reaches
    # run(): the zero Twist and the goal's cancel could no longer go out.
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("mmplan_executor")
    try:
        code = Ros2Executor(node).run()
    except ExecutorError as exc:
        node.get_logger().error(f"mmplan_executor: {exc}")
        code = exc.exit_code
    except KeyboardInterrupt:   # before the base moved (drive_base handles its own)
        node.get_logger().error("mmplan_executor: interrupted before the plan ran")
        code = EXIT_ARM_FAILED
    node.destroy_node()
    rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
