"""ros/gen_control_msgs.py: genpy's control_msgs must be the real package's on the wire (the
MD5 sums a real UR driver's action server checks on connect, as ROS 1 Noetic publishes them)."""

from __future__ import annotations

import json
import subprocess

SYSTEM_PYTHON = "/usr/bin/python3"

NOETIC_MD5 = {
    "FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
    "FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
}

_PROBE = """
import io, json
import control_msgs.msg as m
goal = m.FollowJointTrajectoryGoal()
goal.trajectory.joint_names = ["a"]
goal.path_tolerance = [m.JointTolerance(name="a", position=0.2)]
buf = io.BytesIO(); goal.serialize(buf)
back = m.FollowJointTrajectoryGoal().deserialize(buf.getvalue())
print(json.dumps({"md5": {n: getattr(m, n)._md5sum for n in dir(m) if n[0].isupper()},
                  "tolerance": [back.path_tolerance[0].name, back.path_tolerance[0].position],
                  "aborted_code": m.FollowJointTrajectoryResult.PATH_TOLERANCE_VIOLATED}))
"""


def test_generated_control_msgs_match_noetics_md5_sums_and_round_trip(control_msgs_build):
    res = subprocess.run([SYSTEM_PYTHON, "-c", _PROBE], capture_output=True, text=True,
                         env={"PYTHONPATH": str(control_msgs_build)}, timeout=60)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert {n: out["md5"][n] for n in NOETIC_MD5} == NOETIC_MD5
    assert out["tolerance"] == ["a", 0.2]
    assert out["aborted_code"] == -4
