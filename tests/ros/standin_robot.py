#!/usr/bin/python3
"""A stand-in robot for the executor tests, run by the system's python3 under a real roscore.

It serves a control_msgs/FollowJointTrajectory action (``--arm succeed|abort|reject``),
publishes sensor_msgs/JointState on /joint_states and nav_msgs/Odometry on /odom at 50 Hz, and
records what the executor sends: every geometry_msgs/Twist on /cmd_vel with its wall-clock
receive time, the goal and when it ended, and the nav_msgs/Path on --path-topic, subscribed
only once the goal has arrived (so only a latched path is seen). Records are JSON lines in
``--out``, flushed as they come. It touches ``--ready`` once its action server is up and its
subscribers are registered.

Arm modes: ``succeed`` accepts and succeeds at T0 + the last point's time_from_start (T0 = the
goal's trajectory.header.stamp); ``abort`` accepts and aborts at T0 + ``--abort-after`` s;
``reject`` rejects the goal on arrival.
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time
from pathlib import Path
from typing import Any

import actionlib
import rospy
from control_msgs.msg import FollowJointTrajectoryAction, FollowJointTrajectoryResult
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64


class Recorder:
    """JSON lines, one per event, written and flushed under a lock (callbacks run in threads)."""

    def __init__(self, path: Path) -> None:
        self._file = path.open("a")
        self._lock = threading.Lock()

    def write(self, kind: str, **fields: Any) -> None:
        with self._lock:
            self._file.write(json.dumps({"kind": kind, **fields}) + "\n")
            self._file.flush()


def _stamp_s(stamp: Any) -> float:
    return stamp.secs + stamp.nsecs * 1e-9


def on_twist(rec: Recorder, msg: Twist) -> None:
    rec.write("twist", t_recv=time.time(), v=msg.linear.x, omega=msg.angular.z,
              rest=[msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y])


def on_path(rec: Recorder, msg: PathMsg) -> None:
    rec.write("path", frame_id=msg.header.frame_id, stamp=_stamp_s(msg.header.stamp),
              poses=[[_stamp_s(p.header.stamp), p.header.frame_id, p.pose.position.x,
                      p.pose.position.y, p.pose.orientation.z, p.pose.orientation.w]
                     for p in msg.poses])


class ArmServer:
    """FollowJointTrajectory with a scripted outcome."""

    def __init__(self, name: str, mode: str, abort_after_s: float, rec: Recorder,
                 path_topic: str) -> None:
        self.mode, self.abort_after_s, self.rec = mode, abort_after_s, rec
        self.path_topic, self.path_sub = path_topic, None
        self.cancelled = threading.Event()
        self.goal_at: list[float] = []   # when goals came (time.time())
        self.server = actionlib.ActionServer(name, FollowJointTrajectoryAction,
                                             goal_cb=self.on_goal, cancel_cb=self.on_cancel,
                                             auto_start=False)
        self.server.start()

    def on_goal(self, handle: Any) -> None:
        self.goal_at.append(time.time())
        goal = handle.get_goal()
        traj = goal.trajectory
        if self.path_sub is None:
            # subscribed only now, after the executor published its path: a latched path
            # still arrives, a plain one would not
            self.path_sub = rospy.Subscriber(self.path_topic, PathMsg,
                                             lambda m: on_path(self.rec, m))
        self.rec.write("goal", t_recv=time.time(), stamp=_stamp_s(traj.header.stamp),
                       joint_names=list(traj.joint_names),
                       points=[[list(p.positions), list(p.velocities),
                                _stamp_s(p.time_from_start)] for p in traj.points],
                       path_tolerance=[[t.name, t.position] for t in goal.path_tolerance],
                       goal_tolerance=[[t.name, t.position] for t in goal.goal_tolerance],
                       goal_time_tolerance=_stamp_s(goal.goal_time_tolerance))
        if self.mode == "reject":
            self.rec.write("end", t=time.time(), outcome="rejected")
            handle.set_rejected(FollowJointTrajectoryResult(error_code=-1), "stand-in rejects")
            return
        handle.set_accepted()
        t0_s = _stamp_s(traj.header.stamp)
        end_s = t0_s + (self.abort_after_s if self.mode == "abort"
                        else _stamp_s(traj.points[-1].time_from_start))
        threading.Thread(target=self.finish, args=(handle, end_s), daemon=True).start()

    def on_cancel(self, handle: Any) -> None:
        self.cancelled.set()
        self.rec.write("cancel", t=time.time())
        handle.set_canceled()

    def finish(self, handle: Any, end_s: float) -> None:
        time.sleep(max(0.0, end_s - time.time()))
        if self.cancelled.is_set():
            return
        if self.mode == "abort":
            self.rec.write("end", t=time.time(), outcome="aborted")
            handle.set_aborted(FollowJointTrajectoryResult(error_code=-4), "stand-in aborts")
        else:
            self.rec.write("end", t=time.time(), outcome="succeeded")
            handle.set_succeeded(FollowJointTrajectoryResult(error_code=0))


def speed_scaling(args: argparse.Namespace, arm: ArmServer) -> float:
    """The factor to report: --speed-scaling, or --scaling-drop-to once --scaling-drop-after
    seconds have passed since the first goal."""
    if arm.goal_at and time.time() - arm.goal_at[0] >= args.scaling_drop_after:
        return args.scaling_drop_to
    return args.speed_scaling


def publish_state(args: argparse.Namespace, arm: ArmServer) -> None:
    """JointState (names as given, with an extra joint first), Odometry and, if asked, the
    UR driver's speed scaling factor at 50 Hz."""
    js_pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
    odom_pub = rospy.Publisher("/odom", Odometry, queue_size=10)
    scaling_pub = rospy.Publisher("/speed_scaling_factor", Float64, queue_size=10)
    x, y, yaw = args.odom
    rate = rospy.Rate(50)
    while not rospy.is_shutdown():
        js = JointState(name=["gripper_joint", *args.joint_names],
                        position=[0.5, *args.joints])
        js.header.stamp = rospy.Time.now()
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id = js.header.stamp, "odom"
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z = math.sin(yaw / 2)
        odom.pose.pose.orientation.w = math.cos(yaw / 2)
        js_pub.publish(js)
        odom_pub.publish(odom)
        if args.speed_scaling is not None:
            scaling_pub.publish(Float64(speed_scaling(args, arm)))
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            return


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--ready", type=Path, required=True)
    ap.add_argument("--arm", choices=("succeed", "abort", "reject"), default="succeed")
    ap.add_argument("--abort-after", type=float, default=1.0)
    ap.add_argument("--action", default="/scaled_pos_joint_traj_controller/"
                    "follow_joint_trajectory")
    ap.add_argument("--joint-names", nargs=6, required=True)
    ap.add_argument("--joints", nargs=6, type=float, required=True)
    ap.add_argument("--odom", nargs=3, type=float, required=True)
    ap.add_argument("--path-topic", default="/mmplan/planned_path")
    ap.add_argument("--speed-scaling", type=float, default=None)
    ap.add_argument("--scaling-drop-to", type=float, default=None)
    ap.add_argument("--scaling-drop-after", type=float, default=float("inf"))
    return ap.parse_args(rospy.myargv()[1:])


def main() -> None:
    args = parse_args()
    rospy.init_node("standin_robot")
    rec = Recorder(args.out)
    rospy.Subscriber("/cmd_vel", Twist, lambda m: on_twist(rec, m), queue_size=1000,
                     tcp_nodelay=True)
    arm = ArmServer(args.action, args.arm, args.abort_after, rec, args.path_topic)
    args.ready.touch()
    publish_state(args, arm)


if __name__ == "__main__":
    main()
