"""ros/mmplan_executor.py on a real roscore, against the real mmplan service (and a stub HTTP
planner where the test needs to see the request): the stand-in robot (tests/ros/standin_robot.py)
serves the arm's FollowJointTrajectory action, publishes /joint_states and /odom, and records
every /cmd_vel Twist with its receive time.

The plan is the seed's ellipse cut to its first 16 samples (3 s, free end), so a run takes
about 4 s.
"""

from __future__ import annotations

import json
import math
import signal
import threading
import time
from http.server import BaseHTTPRequestHandler, HTTPServer
from typing import Any

import httpx
import pytest

UR_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
             "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
SAMPLES = 16
COMMAND_LATENCY_MAX_S = 0.030   # a command's first Twist after its time_from_start (issue 13)
STOP_LATENCY_MAX_S = 0.100      # the zero Twist after a failed goal (issue 13)
EARLY_SLACK_S = 0.002           # clocks are one machine's: a Twist is never early by more


def _secs(d: dict[str, int]) -> float:
    return d["sec"] + d["nanosec"] * 1e-9


@pytest.fixture(scope="module")
def short_request(service) -> dict[str, Any]:
    """The seed's ellipse (GET /examples/ellipse) cut to its first samples, free end."""
    ellipse = httpx.get(service.url + "/examples/ellipse", timeout=10).json()
    traj = {k: v[:SAMPLES] for k, v in ellipse["trajectory"].items()}
    return {**ellipse, "trajectory": traj, "cyclic": False, "boundary": "free",
            "max_solve_time_s": 60}


@pytest.fixture(scope="module")
def robot_start(service, short_request) -> dict[str, list[float]]:
    """A start the short request can be planned from: the first state of a plan of it."""
    plan = httpx.post(service.url + "/plan", json=short_request, timeout=120).json()
    return {"joints": plan["joints"]["positions"][0], "odom": plan["base"]["poses"][0]}


def _commands(plan: dict[str, Any]) -> list[tuple[float, float, float]]:
    return [(_secs(c["time_from_start"]), c["twist"]["linear"]["x"], c["twist"]["angular"]["z"])
            for c in plan["ros"]["base_commands"]]


def _command_index(cmds: list[tuple[float, float, float]], twist: dict[str, Any],
                   elapsed_s: float) -> int:
    """The latest command with this Twist's values at or before elapsed_s (values repeat)."""
    matches = [k for k, (t, v, w) in enumerate(cmds)
               if v == twist["v"] and w == twist["omega"] and t <= elapsed_s + EARLY_SLACK_S]
    assert matches, f"Twist {twist} at {elapsed_s:.4f} s matches no command due by then"
    return matches[-1]


def test_executor_runs_the_plan_from_the_robots_state_and_stops_the_base(
        service, short_request, robot_start, start_standin, run_executor, tmp_path):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **robot_start)
    plan_out = tmp_path / "plan.json"
    res = run_executor(service.url, short_request, plan_out=plan_out)
    assert res.returncode == 0, res.stderr
    plan = json.loads(plan_out.read_text())
    # the request started at the robot's state: the plan's first state is it
    assert plan["joints"]["positions"][0] == pytest.approx(robot_start["joints"], abs=1e-6)
    assert plan["base"]["poses"][0] == pytest.approx(robot_start["odom"], abs=1e-6)

    (goal,) = robot.events("goal")
    t0 = goal["stamp"]
    assert goal["t_recv"] < t0, "the goal must arrive before its own start stamp"
    sent = plan["ros"]["joint_trajectory"]
    assert goal["joint_names"] == sent["joint_names"]
    assert [p[0] for p in goal["points"]] == [p["positions"] for p in sent["points"]]
    assert [p[2] for p in goal["points"]] == pytest.approx(
        [_secs(p["time_from_start"]) for p in sent["points"]], abs=1e-9)

    twists, cmds = robot.events("twist"), _commands(plan)
    (end,) = robot.events("end")
    assert twists[-1]["v"] == twists[-1]["omega"] == 0.0, "the last Twist must be zero"
    assert twists[-1]["t_recv"] - t0 >= cmds[-1][0] - EARLY_SLACK_S
    assert all(t["rest"] == [0.0] * 4 for t in twists)
    first_seen: dict[int, float] = {}
    for tw in twists[:-1]:
        elapsed_s = tw["t_recv"] - t0
        assert elapsed_s >= -EARLY_SLACK_S, f"a Twist {-elapsed_s:.4f} s before T0"
        k = _command_index(cmds, tw, elapsed_s)
        first_seen.setdefault(k, elapsed_s)
        if k + 1 < len(cmds):   # never held past its successor's time by more than the bound
            assert elapsed_s - cmds[k + 1][0] <= COMMAND_LATENCY_MAX_S
    delays_ms = {k: 1e3 * (first_seen[k] - cmds[k][0]) for k in first_seen}
    assert sorted(first_seen) == list(range(len(cmds))), "every command must go out"
    print(f"command delays: max {max(delays_ms.values()):.1f} ms, "
          f"mean {sum(delays_ms.values()) / len(delays_ms):.1f} ms over {len(delays_ms)}")
    assert max(delays_ms.values()) <= 1e3 * COMMAND_LATENCY_MAX_S, delays_ms
    assert end["outcome"] == "succeeded"


def test_executor_sends_the_answers_tolerances_and_a_latched_path(
        service, short_request, robot_start, start_standin, run_executor, tmp_path):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **robot_start)
    plan_out = tmp_path / "plan.json"
    assert run_executor(service.url, short_request, plan_out=plan_out).returncode == 0
    plan = json.loads(plan_out.read_text())
    (goal,) = robot.events("goal")
    own = plan["ros"]["follow_joint_trajectory_goal"]   # the answer's own go out as they are
    for field in ("path_tolerance", "goal_tolerance"):
        assert own[field] and goal[field] == [[t["name"], t["position"]] for t in own[field]]
    assert goal["goal_time_tolerance"] == pytest.approx(_secs(own["goal_time_tolerance"]))

    (path,) = robot.events("path")   # subscribed after the goal came: seen only if latched
    assert path["frame_id"] == "odom" and path["stamp"] == pytest.approx(goal["stamp"])
    assert len(path["poses"]) == SAMPLES
    for (stamp, frame, x, y, qz, qw), t, pose in zip(path["poses"], plan["times"],
                                                      plan["base"]["poses"], strict=True):
        assert frame == "odom"
        assert stamp - goal["stamp"] == pytest.approx(t - plan["times"][0], abs=1e-6)
        assert [x, y] == pytest.approx(pose[:2], abs=1e-12)
        assert math.atan2(2 * qz * qw, 1 - 2 * qz * qz) == pytest.approx(
            math.atan2(math.sin(pose[2]), math.cos(pose[2])), abs=1e-9)


def test_rejected_goal_stops_the_base_at_once_and_exits_1(
        service, short_request, robot_start, start_standin, run_executor):
    robot = start_standin(arm="reject", joint_names=UR_JOINTS, **robot_start)
    res = run_executor(service.url, short_request)
    assert res.returncode == 1, res.stderr
    (end,) = robot.events("end")
    twists = robot.events("twist")
    assert twists and all(t["v"] == t["omega"] == 0.0 for t in twists), \
        "a rejected goal must not move the base"
    print(f"stop after reject: {1e3 * (twists[0]['t_recv'] - end['t']):.1f} ms")
    assert twists[0]["t_recv"] - end["t"] <= STOP_LATENCY_MAX_S
    assert "base stopped" in res.stderr


def test_aborted_goal_stops_the_base_within_100_ms_and_exits_1(
        service, short_request, robot_start, start_standin, run_executor):
    robot = start_standin(arm="abort", abort_after_s=1.0, joint_names=UR_JOINTS, **robot_start)
    res = run_executor(service.url, short_request)
    assert res.returncode == 1, res.stderr
    (end,) = robot.events("end")
    twists = robot.events("twist")
    assert any(t["v"] != 0.0 for t in twists if t["t_recv"] < end["t"]), \
        "the base must have been moving before"
    # a command the node sent while the abort was on its way may still arrive; then a zero
    stop = next(i for i, t in enumerate(twists)
                if t["t_recv"] >= end["t"] and t["v"] == t["omega"] == 0.0)
    print(f"stop after abort: {1e3 * (twists[stop]['t_recv'] - end['t']):.1f} ms")
    assert twists[stop]["t_recv"] - end["t"] <= STOP_LATENCY_MAX_S
    assert all(t["v"] == t["omega"] == 0.0 for t in twists[stop:]), "nothing may move it again"


def test_planner_error_is_logged_with_its_message_and_exits_2(
        service, short_request, robot_start, start_standin, run_executor):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **robot_start)
    bad = json.loads(json.dumps(short_request))
    bad["trajectory"]["times"][3] = bad["trajectory"]["times"][2]   # not strictly increasing
    res = run_executor(service.url, bad)
    assert res.returncode == 2, res.stderr
    assert "HTTP 422" in res.stderr and "increasing" in res.stderr
    assert robot.events("goal") == [] and robot.events("twist") == []


class _StubPlanner:
    """A stand-in /plan on a loopback port: keeps each request body, answers as told."""

    def __init__(self, status: int, answer: dict[str, Any]) -> None:
        self.requests: list[dict[str, Any]] = []
        stub = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 (http.server's name)
                stub.requests.append(json.loads(self.rfile.read(
                    int(self.headers["Content-Length"]))))
                body = json.dumps(answer).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: Any) -> None:
                pass

        self.server = HTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_port}"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()


def test_start_is_filled_by_joint_name_and_odometry_with_the_joint_prefix(
        short_request, start_standin, run_executor):
    q_rad = [0.1, -1.2, 1.3, -0.4, 1.5, -0.6]
    prefixed = ["ur_" + n for n in UR_JOINTS]
    # names in another order than the UR's: the node must go by name
    order = [3, 0, 5, 1, 4, 2]
    robot = start_standin(arm="reject", joint_names=[prefixed[i] for i in order],
                          joints=[q_rad[i] for i in order], odom=[1.5, -0.25, 2.0])
    stub = _StubPlanner(422, {"status": "infeasible", "message": "stub says no"})
    res = run_executor(stub.url, short_request, joint_prefix="ur_")
    assert res.returncode == 2 and "stub says no" in res.stderr
    (sent,) = stub.requests
    assert sent["start"]["joints"] == q_rad
    assert sent["start"]["base"] == pytest.approx([1.5, -0.25, 2.0], abs=1e-12)
    assert sent["trajectory"] == short_request["trajectory"]
    assert robot.events("goal") == []


def test_goal_joint_names_carry_the_prefix(short_request, robot_start, start_standin,
                                           run_executor, service):
    plan = httpx.post(service.url + "/plan", json=short_request, timeout=120).json()
    prefixed = ["ur_" + n for n in UR_JOINTS]
    robot = start_standin(arm="reject", joint_names=prefixed, **robot_start)
    stub = _StubPlanner(200, plan)
    assert run_executor(stub.url, short_request, joint_prefix="ur_").returncode == 1
    (goal,) = robot.events("goal")
    assert goal["joint_names"] == prefixed
    assert [t[0] for t in goal["path_tolerance"]] == prefixed


def _duration(t_s: float) -> dict[str, int]:
    ns = round(t_s * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def _stub_plan(arm_end_s: float, base_commands: list[tuple[float, float]]) -> dict[str, Any]:
    """A plan answer of the layout the node reads: the arm standing still from 0 to
    arm_end_s, the base given (time_from_start s, v m/s) commands."""
    points = [{"positions": [0.0] * 6, "velocities": [0.0] * 6, "accelerations": [],
               "effort": [], "time_from_start": _duration(t)} for t in (0.0, arm_end_s)]
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {"times": [0.0, arm_end_s], "base": {"poses": [[0.0, 0.0, 0.0]] * 2},
            "ros": {"joint_trajectory": {"header": {"stamp": _duration(0.0), "frame_id": ""},
                                         "joint_names": UR_JOINTS, "points": points},
                    "base_commands": [{"time_from_start": _duration(t),
                                       "twist": {"linear": {**zero, "x": v}, "angular": zero}}
                                      for t, v in base_commands]}}


STILL = {"joints": [0.0] * 6, "odom": [0.0, 0.0, 0.0]}


def _cancelled(robot: Any, within_s: float = 3.0) -> bool:
    """Whether the stand-in's action server saw a cancel (it travels on its own topic)."""
    end = time.monotonic() + within_s
    while not robot.events("cancel") and time.monotonic() < end:
        time.sleep(0.05)
    return bool(robot.events("cancel"))


def test_ctrl_c_stops_the_base_and_cancels_the_arms_goal(
        short_request, start_standin, start_executor):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **STILL)
    stub = _StubPlanner(200, _stub_plan(20.0, [(0.0, 0.1), (20.0, 0.0)]))
    proc = start_executor(stub.url, short_request)
    end = time.monotonic() + 60
    while not robot.events("twist") or robot.events("twist")[-1]["v"] == 0.0:
        assert time.monotonic() < end and proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    t_interrupt = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 1, err
    after = [t for t in robot.events("twist") if t["t_recv"] >= t_interrupt]
    assert after and after[-1]["v"] == after[-1]["omega"] == 0.0, err + \
        "the base must get a zero Twist when the node is interrupted"
    assert _cancelled(robot), "the arm's goal must be cancelled"
    assert "cancelled" in err


def test_an_arm_goal_that_outlasts_the_base_stream_is_awaited_to_its_end(
        short_request, start_standin, run_executor):
    # The base drives for 1 s and then stands (its stream holds a command only where it
    # changes) while the arm runs on to 8 s: the node waits for the arm's end.
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **STILL)
    stub = _StubPlanner(200, _stub_plan(8.0, [(0.0, 0.1), (1.0, 0.0)]))
    res = run_executor(stub.url, short_request)
    assert res.returncode == 0, res.stderr
    assert robot.events("cancel") == []
    assert [e["outcome"] for e in robot.events("end")] == ["succeeded"]


def test_a_plan_whose_last_point_moves_is_warned_about(short_request, start_standin,
                                                       run_executor, service):
    # short_request ends free: its plan's last point moves; its first is the robot's state.
    plan = httpx.post(service.url + "/plan", json=short_request, timeout=120).json()
    robot = start_standin(arm="reject", joint_names=UR_JOINTS, **STILL)
    res = run_executor(_StubPlanner(200, plan).url, short_request)
    assert res.returncode == 1 and robot.events("goal")
    assert "the last point moves" in res.stderr and "end_at_rest" in res.stderr


def test_a_speed_scaling_under_100_percent_keeps_the_robot_still(
        short_request, start_standin, run_executor):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **STILL,
                          scaling=("--speed-scaling", "0.5"))
    stub = _StubPlanner(200, _stub_plan(5.0, [(0.0, 0.1), (5.0, 0.0)]))
    res = run_executor(stub.url, short_request)
    assert res.returncode == 1 and "speed scaling is 0.5" in res.stderr, res.stderr
    assert robot.events("goal") == []
    assert all(t["v"] == t["omega"] == 0.0 for t in robot.events("twist"))


def test_a_speed_scaling_drop_stops_the_base_and_cancels_the_goal(
        short_request, start_standin, run_executor):
    robot = start_standin(arm="succeed", joint_names=UR_JOINTS, **STILL,
                          scaling=("--speed-scaling", "1.0", "--scaling-drop-to", "0.3",
                                   "--scaling-drop-after", "1.5"))
    stub = _StubPlanner(200, _stub_plan(10.0, [(0.0, 0.1), (10.0, 0.0)]))
    res = run_executor(stub.url, short_request)
    assert res.returncode == 1 and "speed scaling is 0.3" in res.stderr, res.stderr
    (goal,) = robot.events("goal")
    twists = robot.events("twist")
    assert any(t["v"] != 0.0 for t in twists), "the base drove while the scaling was 1"
    assert twists[-1]["v"] == 0.0 and twists[-1]["t_recv"] - goal["t_recv"] < 4.0
    assert _cancelled(robot)
