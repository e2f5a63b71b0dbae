"""A local ``mmplan serve`` process on a free loopback port, for the benchmarks and the tests.

The one server starter of the repository: ``bench/load.py`` and ``bench/warm_http.py`` measure
against it, ``tests/conftest.py`` serves the service tests from it. It lives in ``bench/``
(not in ``app/``, which ships in the service image, nor in ``tests/``, which the benchmarks
should not import), next to the load benchmark whose functions the tests already call.
"""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
LOOPBACK = "127.0.0.1"


class ServiceStartError(RuntimeError):
    """The service exited, or did not answer /health with every worker alive, in time."""


@dataclass(frozen=True)
class Service:
    """A running ``mmplan serve``: its URL, its process and the file it logs to."""

    url: str
    proc: subprocess.Popen
    log: Path


def free_port() -> int:
    """A TCP port free on the loopback interface right now."""
    with socket.socket() as s:
        s.bind((LOOPBACK, 0))
        return s.getsockname()[1]


def start_service(log_path: Path, *, workers: int = 1, defaults: bool = False,
                  timeout_s: float = 90.0, **env: str) -> Service:
    """Start ``python -m app.cli serve`` on a free loopback port, logging to ``log_path``, and
    return once /health answers with all ``workers`` solver processes alive.

    ``env`` sets more variables (``MMPLAN_QUEUE_SIZE="2"``; a ``MMPLAN_WORKERS`` there wins
    over ``workers``). With ``defaults`` no MMPLAN_* variable is inherited and the host is not
    set: the service binds where it does by default (the security tests check it is loopback).
    Raises :class:`ServiceStartError` with the end of the log when it does not come up.
    """
    port = free_port()
    if defaults:
        base = {k: v for k, v in os.environ.items() if not k.startswith("MMPLAN_")}
    else:
        base = {**os.environ, "MMPLAN_HOST": LOOPBACK}
    full_env = {**base, "MMPLAN_PORT": str(port), "MMPLAN_WORKERS": str(workers), **env}
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve"], cwd=ROOT,
                                env=full_env, stdout=log, stderr=subprocess.STDOUT)
    service = Service(url=f"http://{LOOPBACK}:{port}", proc=proc, log=log_path)
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and proc.poll() is None:
        if _all_workers_alive(service.url):
            return service
        time.sleep(0.1)
    stop_service(service)
    raise ServiceStartError("the service did not start:\n" + log_path.read_text()[-3000:])


def _all_workers_alive(url: str) -> bool:
    with contextlib.suppress(httpx.HTTPError, ValueError, KeyError):
        r = httpx.get(url + "/health", timeout=2)
        health = r.json()
        return r.status_code == 200 and health["workers_alive"] == health["workers"]
    return False


def stop_service(service: Service, timeout_s: float = 20.0) -> None:
    """SIGTERM (a graceful shutdown), then SIGKILL after ``timeout_s``."""
    proc = service.proc
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
