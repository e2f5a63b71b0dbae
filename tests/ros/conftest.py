"""Fixtures of the ROS 1 executor tests: Debian's ROS packages, a real roscore on a free port,
genpy-generated control_msgs, the stand-in robot and a runner for the node.

Everything ROS runs under the system's /usr/bin/python3 (where Debian installs rospy), as
subprocesses; the tests themselves run in the project's venv. The tests are skipped, saying
so, only when the Debian ROS packages are missing and cannot be installed (.ci/run installs
them beforehand).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
import xmlrpc.client
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROS_DIR = ROOT / "ros"
HERE = Path(__file__).resolve().parent
SYSTEM_PYTHON = "/usr/bin/python3"
ROS_DEBS = ("ros-core", "python3-rospy", "python3-actionlib", "python3-genpy", "python3-genmsg",
            "python3-trajectory-msgs", "python3-geometry-msgs", "python3-sensor-msgs",
            "python3-nav-msgs")
ROS_MODULES = ("rospy", "actionlib", "genpy", "genmsg", "trajectory_msgs.msg",
               "geometry_msgs.msg", "sensor_msgs.msg", "nav_msgs.msg", "actionlib_msgs.msg")


def _ros_missing() -> str:
    """'' when roscore and the ROS Python modules are there, else what is missing."""
    if not shutil.which("roscore"):
        return "no roscore"
    if not Path(SYSTEM_PYTHON).exists():
        return f"no {SYSTEM_PYTHON}"
    code = "import " + ", ".join(ROS_MODULES)
    res = subprocess.run([SYSTEM_PYTHON, "-c", code], capture_output=True, text=True)
    return "" if res.returncode == 0 else res.stderr.strip().splitlines()[-1]


def _try_install() -> str:
    if os.geteuid() != 0 or not shutil.which("apt-get"):
        return "not root or no apt-get"
    try:
        subprocess.run(["apt-get", "update", "-qq"], capture_output=True, timeout=300)
        res = subprocess.run(["apt-get", "install", "-y", "-qq", *ROS_DEBS],
                             capture_output=True, text=True, timeout=1200,
                             env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"apt-get failed: {exc}"
    return "" if res.returncode == 0 else f"apt-get failed: {res.stderr[-300:]}"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def control_msgs_build(tmp_path_factory) -> Path:
    """A build folder with genpy's control_msgs (generated now, from ros/control_msgs)."""
    missing = _ros_missing()
    if missing:
        why = _try_install()
        missing = _ros_missing()
        if missing:
            how = why or "apt-get install " + " ".join(ROS_DEBS)
            pytest.skip(f"SKIPPED ROS 1 test: Debian's ROS packages are missing ({missing}) and "
                        f"could not be installed ({how})")
    build = tmp_path_factory.mktemp("ros_build")
    res = subprocess.run([SYSTEM_PYTHON, str(ROS_DIR / "gen_control_msgs.py"), str(build)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return build


def _wait_for_master(uri: str, proc: subprocess.Popen, timeout_s: float = 30.0) -> None:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if proc.poll() is not None:
            pytest.fail(f"roscore exited with {proc.returncode}")
        try:
            code, _, _ = xmlrpc.client.ServerProxy(uri).getSystemState("/pytest")
            if code == 1:
                return
        except OSError:
            pass
        time.sleep(0.1)
    pytest.fail(f"no ROS master on {uri} after {timeout_s} s")


@pytest.fixture
def ros_env(control_msgs_build, tmp_path) -> Iterator[dict[str, str]]:
    """A real roscore on a free port; the environment (ROS_MASTER_URI ...) to run nodes in."""
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = {**os.environ, "ROS_MASTER_URI": uri, "ROS_IP": "127.0.0.1",
           "ROS_HOME": str(tmp_path / "ros_home"), "PYTHONPATH": str(control_msgs_build),
           "PYTHONUNBUFFERED": "1"}
    env.pop("ROS_HOSTNAME", None)
    with open(tmp_path / "roscore.log", "wb") as log:
        proc = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        _wait_for_master(uri, proc)
        yield env
    finally:
        _stop_group(proc)


def _stop_group(proc: subprocess.Popen) -> None:
    """SIGINT to the process group we started (roscore's master and rosout), then SIGKILL."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


class Standin:
    """The stand-in robot process (tests/ros/standin_robot.py) and its JSON-lines record."""

    def __init__(self, proc: subprocess.Popen, record: Path) -> None:
        self.proc, self.record = proc, record

    def events(self, kind: str | None = None) -> list[dict[str, Any]]:
        rows = [json.loads(line) for line in self.record.read_text().splitlines() if line]
        return [r for r in rows if kind is None or r["kind"] == kind]


@pytest.fixture
def start_standin(ros_env, tmp_path) -> Iterator[Callable[..., Standin]]:
    """start_standin(arm=..., joints=..., odom=..., joint_names=...) -> a running Standin."""
    started: list[subprocess.Popen] = []

    def start(*, arm: str, joints: list[float], odom: list[float], joint_names: list[str],
              abort_after_s: float = 1.0, scaling: tuple[str, ...] = ()) -> Standin:
        record, ready = tmp_path / f"standin{len(started)}.jsonl", tmp_path / "standin.ready"
        ready.unlink(missing_ok=True)
        cmd = [SYSTEM_PYTHON, str(HERE / "standin_robot.py"), "--out", str(record),
               "--ready", str(ready), "--arm", arm, "--abort-after", str(abort_after_s),
               "--joint-names", *joint_names, "--joints", *map(repr, joints),
               "--odom", *map(repr, odom), *scaling]
        with open(tmp_path / "standin.log", "ab") as log:
            proc = subprocess.Popen(cmd, env=ros_env, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
        started.append(proc)
        end = time.monotonic() + 30
        while not ready.exists():
            if proc.poll() is not None or time.monotonic() > end:
                pytest.fail("the stand-in robot did not start:\n" +
                            (tmp_path / "standin.log").read_text())
            time.sleep(0.05)
        return Standin(proc, record)

    yield start
    for proc in started:
        _stop_group(proc)


@pytest.fixture
def start_executor(ros_env, tmp_path) -> Iterator[Callable[..., subprocess.Popen]]:
    """start_executor(url, request: dict, **params) starts ros/mmplan_executor.py (its
    stdout and stderr piped, text)."""
    started: list[subprocess.Popen] = []

    def start(url: str, request: dict[str, Any], **params: Any) -> subprocess.Popen:
        request_path = tmp_path / "job.json"
        request_path.write_text(json.dumps(request))
        args = [f"_url:={url}", f"_request:={request_path}",
                *(f"_{k}:={v}" for k, v in params.items())]
        proc = subprocess.Popen([SYSTEM_PYTHON, str(ROS_DIR / "mmplan_executor.py"), *args],
                                env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


@pytest.fixture
def run_executor(start_executor) -> Callable[..., subprocess.CompletedProcess]:
    """run_executor(url, request: dict, **params) runs ros/mmplan_executor.py to its end."""

    def run(url: str, request: dict[str, Any], **params: Any) -> subprocess.CompletedProcess:
        proc = start_executor(url, request, **params)
        out, err = proc.communicate(timeout=180)
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)

    return run
