"""Shared fixtures of the service tests: a real `mmplan serve` process on a loopback port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_service(log_path: Path, defaults: bool = False, **env_overrides: str) -> dict:
    """Start `python -m app.cli serve` and wait for /health; returns url, proc and log path.

    With ``defaults`` no MMPLAN_* variable is inherited and the host is not set: the service
    binds where it does by default (the security tests check that it is loopback)."""
    port = _free_port()
    if defaults:
        base = {k: v for k, v in os.environ.items() if not k.startswith("MMPLAN_")}
    else:
        base = {**os.environ, "MMPLAN_HOST": "127.0.0.1"}
    env = {**base, "MMPLAN_PORT": str(port), "MMPLAN_WORKERS": "1", **env_overrides}
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve"], cwd=ROOT, env=env,
                                stdout=log, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    end = time.monotonic() + 60
    while True:
        try:
            if httpx.get(url + "/health", timeout=1).status_code == 200:
                return {"url": url, "proc": proc, "log": log_path}
        except httpx.HTTPError:
            pass
        if proc.poll() is not None or time.monotonic() > end:
            proc.kill()
            proc.wait(5)
            pytest.fail("the service did not start:\n" + log_path.read_text())
        time.sleep(0.1)


def stop_service(service: dict) -> None:
    proc = service["proc"]
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


@pytest.fixture(scope="module")
def service(tmp_path_factory):
    """A running service (one solver worker) for the tests of one module."""
    svc = start_service(tmp_path_factory.mktemp("service") / "server.log",
                        MMPLAN_QUEUE_SIZE="2")
    yield svc
    stop_service(svc)
