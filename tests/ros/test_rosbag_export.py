"""app/rosbag_export.py: a real plan (the service's answer for the seed's ellipse, first samples)
written as a ROS 2 bag in both storages and read back with rosbags; every value is compared
with the plan, recomputed here independently (closed-form motion, the URDF chain to tool0)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from app.rosbag_export import BagTopics, add_export_command, joint_transform, urdf_joints, write_bag
from robots.spec import get_robot

SAMPLES = 16
RATE_HZ = 50.0
START_NS = 1_700_000_000_123_456_789
TOPICS = BagTopics()
STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module")
def plan(service) -> dict[str, Any]:
    ellipse = httpx.get(service.url + "/examples/ellipse", timeout=10).json()
    req = {**ellipse, "trajectory": {k: v[:SAMPLES] for k, v in ellipse["trajectory"].items()},
           "cyclic": False, "boundary": "free"}
    res = httpx.post(service.url + "/plan", json=req, timeout=120)
    assert res.status_code == 200, res.text
    return res.json()


@pytest.fixture(scope="module")
def urdf(plan) -> str:
    return get_robot(plan["robot"]).urdf_path.read_text()


def _read(bag: Path) -> tuple[dict[str, list[tuple[int, Any]]], dict[str, Any]]:
    """{topic: [(log time ns, message)]} and {topic: connection} of a bag."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with Reader(bag) as reader:
        conns = {c.topic: c for c in reader.connections}
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                (t_ns, STORE.deserialize_cdr(raw, conn.msgtype)))
    return out, conns


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def bag(request, plan, urdf, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"bag_{request.param}") / "plan_bag"
    counts = write_bag(plan, out, request.param, urdf, rate_hz=RATE_HZ, start_ns=START_NS)
    messages, conns = _read(out)
    assert counts == {topic: len(rows) for topic, rows in messages.items()}
    return {"storage": request.param, "dir": out, "messages": messages, "conns": conns}


def _secs(d: Any) -> float:
    return d.sec + d.nanosec * 1e-9


def _t_rel(plan: dict[str, Any]) -> np.ndarray:
    t = np.asarray(plan["times"])
    return t - t[0]


def test_bag_is_in_the_storage_asked_for(bag):
    suffix = {"mcap": ".mcap", "sqlite3": ".db3"}[bag["storage"]]
    assert [p.suffix for p in bag["dir"].iterdir() if p.name != "metadata.yaml"] == [suffix]


def test_joint_trajectory_is_the_plans_message_at_the_start(bag, plan):
    ((t_ns, msg),) = bag["messages"][TOPICS.joint_trajectory]
    sent = plan["ros"]["joint_trajectory"]
    assert t_ns == START_NS and _secs(msg.header.stamp) == 0.0
    assert msg.joint_names == sent["joint_names"]
    assert len(msg.points) == len(sent["points"]) == SAMPLES
    for got, want in zip(msg.points, sent["points"], strict=True):
        assert got.positions.tolist() == want["positions"]
        assert got.velocities.tolist() == want["velocities"]
        assert got.accelerations.tolist() == want["accelerations"]
        assert (got.time_from_start.sec, got.time_from_start.nanosec) == \
            (want["time_from_start"]["sec"], want["time_from_start"]["nanosec"])


def test_cmd_vel_holds_each_command_from_its_stamp_and_ends_at_zero(bag, plan):
    cmds = plan["ros"]["base_commands"]
    t_cmd = [c["time_from_start"]["sec"] * 10**9 + c["time_from_start"]["nanosec"] for c in cmds]
    rows = bag["messages"][TOPICS.cmd_vel]
    stamped = bag["messages"][TOPICS.cmd_vel_stamped]
    assert [t for t, _ in rows] == [t for t, _ in stamped]
    sent_at = {t - START_NS for t, _ in rows}
    assert set(t_cmd) <= sent_at, "every command goes out at its own stamp"
    for (t_ns, tw), (_, ts) in zip(rows[:-1], stamped[:-1], strict=True):
        k = max(i for i, t in enumerate(t_cmd) if t <= t_ns - START_NS)
        want = cmds[k]["twist"]
        assert (tw.linear.x, tw.angular.z) == (want["linear"]["x"], want["angular"]["z"])
        assert (tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y) == (0, 0, 0, 0)
        assert ts.twist == tw and ts.header.frame_id == "base_footprint"
        assert (ts.header.stamp.sec, ts.header.stamp.nanosec) == (0, 0)
    last = rows[-1][1]
    assert (last.linear.x, last.angular.z) == (0.0, 0.0)
    gaps_s = np.diff([t for t, _ in rows]) * 1e-9
    assert gaps_s.max() <= 1 / RATE_HZ + 1e-9, "held at the rate: no 0.5 s timeout mid-plan"


def test_joint_states_follow_the_plans_constant_accelerations(bag, plan):
    t_rel = _t_rel(plan)
    q, qd, qdd = (np.asarray(plan["joints"][k]) for k in ("positions", "velocities",
                                                           "accelerations"))
    rows = bag["messages"][TOPICS.joint_states]
    assert (rows[-1][0] - START_NS) * 1e-9 == pytest.approx(t_rel[-1], abs=1e-9)
    assert len(rows) == math.floor(t_rel[-1] * RATE_HZ + 1e-9) + 2   # the grid and the end
    for t_ns, js in rows:
        t = (t_ns - START_NS) * 1e-9
        k = min(int(np.searchsorted(t_rel, t, side="right")) - 1, len(t_rel) - 2)
        s = t - t_rel[k]
        assert js.name == plan["joint_names"]
        assert js.header.stamp.sec * 10**9 + js.header.stamp.nanosec == t_ns
        np.testing.assert_allclose(js.position, q[k] + qd[k] * s + 0.5 * qdd[k] * s * s,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(js.velocity, qd[k] + qdd[k] * s, rtol=0, atol=1e-8)


def _arc(pose: np.ndarray, v: float, w: float, s: float) -> np.ndarray:
    """Closed-form unicycle motion from pose holding (v, w) for s seconds."""
    x, y, phi = pose
    if abs(w) < 1e-12:
        return np.array([x + v * s * math.cos(phi), y + v * s * math.sin(phi), phi])
    return np.array([x + v / w * (math.sin(phi + w * s) - math.sin(phi)),
                     y - v / w * (math.cos(phi + w * s) - math.cos(phi)), phi + w * s])


def _matrix(tf: Any) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    r = tf.transform.rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [tf.transform.translation.x, tf.transform.translation.y,
                tf.transform.translation.z]
    return T


def test_tf_moves_the_base_along_its_arcs_and_the_arm_to_the_planned_tool_pose(bag, plan):
    t_rel = _t_rel(plan)
    poses, cmd = np.asarray(plan["base"]["poses"]), np.asarray(plan["base"]["velocities"])
    ((_, static),) = bag["messages"][TOPICS.tf_static]
    static_by_child = {tf.child_frame_id: tf for tf in static.transforms}
    rows = bag["messages"][TOPICS.tf]
    for t_ns, msg in rows:
        t = (t_ns - START_NS) * 1e-9
        k = int(np.searchsorted(t_rel, t + 1e-12, side="right")) - 1
        base_tf = msg.transforms[0]
        assert (base_tf.header.frame_id, base_tf.child_frame_id) == ("odom", "base_footprint")
        want = _arc(poses[k], cmd[k, 0], cmd[k, 1], t - t_rel[k])
        got = _matrix(base_tf)
        np.testing.assert_allclose(got[:2, 3], want[:2], rtol=0, atol=1e-9)
        assert math.atan2(got[1, 0], got[0, 0]) == pytest.approx(
            math.atan2(math.sin(want[2]), math.cos(want[2])), abs=1e-9)
        assert [tf.child_frame_id for tf in msg.transforms[1:]] == \
            ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
             "wrist_3_link"]
    # at the first and last sample the chain odom -> tool0 is the plan's achieved tool pose
    for (_, msg), k in ((rows[0], 0), (rows[-1], len(t_rel) - 1)):
        by_child = {tf.child_frame_id: tf for tf in msg.transforms} | static_by_child
        T, frame = np.eye(4), "tool0"
        while frame != "odom":
            T = _matrix(by_child[frame]) @ T
            frame = by_child[frame].header.frame_id
        np.testing.assert_allclose(T[:3, 3], plan["end_effector"]["positions"][k], atol=1e-9)
        from scipy.spatial.transform import Rotation

        want_R = Rotation.from_quat(plan["end_effector"]["orientations"][k]).as_matrix()
        np.testing.assert_allclose(T[:3, :3], want_R, atol=1e-9)


def test_urdf_chain_at_zero_matches_its_fixed_origins(urdf):
    joints = urdf_joints(urdf)
    assert [j.kind for j in joints].count("revolute") == 6
    for j in joints:
        np.testing.assert_allclose(joint_transform(j, 0.0), j.origin, atol=1e-15)


def test_paths_and_robot_description_are_latched_and_exact(bag, plan, urdf):
    t_rel = _t_rel(plan)
    for topic in (TOPICS.base_path, TOPICS.tool_path, TOPICS.robot_description,
                  TOPICS.tf_static):
        (qos,) = bag["conns"][topic].ext.offered_qos_profiles
        assert qos.durability == QosDurability.TRANSIENT_LOCAL and qos.depth == 1
    ((_, desc),) = bag["messages"][TOPICS.robot_description]
    assert desc.data == urdf
    ((_, base),) = bag["messages"][TOPICS.base_path]
    ((_, tool),) = bag["messages"][TOPICS.tool_path]
    for path in (base, tool):
        assert path.header.frame_id == "odom" and len(path.poses) == SAMPLES
        for ps, t in zip(path.poses, t_rel, strict=True):
            assert ps.header.frame_id == "odom"
            assert (ps.header.stamp.sec * 10**9 + ps.header.stamp.nanosec - START_NS) == \
                round(t * 1e9)
    for ps, pose in zip(base.poses, plan["base"]["poses"], strict=True):
        o = ps.pose.orientation
        assert [ps.pose.position.x, ps.pose.position.y, ps.pose.position.z] == \
            [pose[0], pose[1], 0.0]
        assert (o.z, o.w) == pytest.approx((math.sin(pose[2] / 2), math.cos(pose[2] / 2)),
                                           abs=1e-15)
    for ps, xyz, q in zip(tool.poses, plan["end_effector"]["positions"],
                          plan["end_effector"]["orientations"], strict=True):
        p, o = ps.pose.position, ps.pose.orientation
        assert [p.x, p.y, p.z] == xyz and [o.x, o.y, o.z, o.w] == q


def test_both_storages_hold_the_same_messages(plan, urdf, tmp_path):
    contents = []
    for storage in ("mcap", "sqlite3"):
        write_bag(plan, tmp_path / storage, storage, urdf, start_ns=START_NS)
        messages, _ = _read(tmp_path / storage)
        contents.append({topic: [(t, repr(m)) for t, m in rows]
                         for topic, rows in messages.items()})
    assert contents[0] == contents[1]


def test_export_command_writes_a_readable_bag(plan, tmp_path, capsys):
    plan_path = tmp_path / "plan.json"
    plan_path.write_text(json.dumps(plan))
    parser = argparse.ArgumentParser()
    add_export_command(parser.add_subparsers())
    args = parser.parse_args(["export", str(plan_path), "--bag", str(tmp_path / "out"),
                              "--storage", "sqlite3"])
    assert args.func(args) == 0
    messages, _ = _read(tmp_path / "out")
    assert messages[TOPICS.robot_description][0][1].data.startswith("<")
    assert "wrote" in capsys.readouterr().out


def test_export_command_refuses_an_error_answer(tmp_path):
    bad = tmp_path / "error.json"
    bad.write_text(json.dumps({"status": "infeasible", "message": "no"}))
    parser = argparse.ArgumentParser()
    add_export_command(parser.add_subparsers())
    args = parser.parse_args(["export", str(bad), "--bag", str(tmp_path / "out")])
    assert args.func(args) == 2 and not (tmp_path / "out").exists()


def _broken(plan: dict, dotted: str, value) -> dict:
    out = json.loads(json.dumps(plan))
    *path, last = dotted.split(".")
    node = out
    for key in path:
        node = node[key]
    if value is KeyError:
        del node[last]
    else:
        node[last] = value(node[last]) if callable(value) else value
    return out


@pytest.mark.parametrize(("field", "value", "why"), [
    ("times", KeyError, "missing"),
    ("times", lambda t: [t[1], t[0], *t[2:]], "strictly increasing"),
    ("base.poses", lambda rows: [rows[0], [0.0, 0.0], *rows[2:]], "numbers"),
    ("base.poses", lambda rows: [[None, 0.0, 0.0], *rows[1:]], "finite"),
    ("joints.accelerations", lambda rows: [], None),          # not read: still a plan
    ("ros.base_commands", lambda cmds: [], "non-empty"),
    ("ros.base_commands", KeyError, "missing"),
    ("ros.joint_trajectory.points", lambda pts: [None, *pts[1:]], "not a point"),
    ("joints.positions", lambda rows: rows[:-1], "rows of 6"),
    ("end_effector.orientations", lambda rows: [[1e308 * 10, 0, 0, 1], *rows[1:]], "finite"),
])
def test_export_command_refuses_a_malformed_plan_naming_the_field(plan, tmp_path, capsys,
                                                                  field, value, why):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(_broken(plan, field, value)).replace("Infinity", "1e999"))
    parser = argparse.ArgumentParser()
    add_export_command(parser.add_subparsers())
    args = parser.parse_args(["export", str(path), "--bag", str(tmp_path / "out")])
    code = args.func(args)
    if why is None:
        assert code == 0
        return
    assert code == 2 and not (tmp_path / "out").exists()
    out = capsys.readouterr().out
    assert f"{field}" in out and why in out


@pytest.mark.parametrize("rate", ["0", "-1", "nan", "inf", "1e6", "x"])
def test_export_command_refuses_a_rate_no_controller_runs_at(rate, capsys):
    parser = argparse.ArgumentParser()
    add_export_command(parser.add_subparsers())
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["export", "plan.json", "--bag", "out", f"--rate={rate}"])
    assert exc.value.code == 2 and "--rate" in capsys.readouterr().err


def test_prefixed_joint_names_still_move_the_urdf_joints(plan, urdf, tmp_path):
    prefixed = json.loads(json.dumps(plan))
    prefixed["ros"]["joint_trajectory"]["joint_names"] = \
        ["ur_" + n for n in plan["ros"]["joint_trajectory"]["joint_names"]]
    write_bag(prefixed, tmp_path / "bag", "mcap", urdf, start_ns=START_NS)
    messages, _ = _read(tmp_path / "bag")
    _, js = messages[TOPICS.joint_states][0]
    _, tf = messages[TOPICS.tf][0]
    assert js.name[0] == "ur_shoulder_pan_joint"
    assert len(tf.transforms) == 7, "the base and the six arm joints"
