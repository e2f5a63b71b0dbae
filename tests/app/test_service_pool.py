"""The worker pool on its own, with test-only jobs that sleep, hang or crash (no planning)."""

from __future__ import annotations

import asyncio
import os
import signal
import time

import pytest
from worker_jobs import crash_job, pid_job, sleep_job

from app.settings import Settings
from app.workers import (
    JobFailedError,
    PoolBusyError,
    PoolClosedError,
    WorkerDiedError,
    WorkerPool,
    WorkerTimeoutError,
)


@pytest.fixture(scope="module")
def pool():
    with WorkerPool(2, 1, warm=False) as p:
        yield p


def test_jobs_run_in_separate_niced_processes(pool):
    pid = pool.run_sync(pid_job, timeout_s=30)
    assert pid != os.getpid() and pid in pool.pids()
    assert os.getpriority(os.PRIO_PROCESS, pid) >= os.getpriority(os.PRIO_PROCESS, 0)


def test_errors_in_a_job_come_back_with_the_remote_traceback(pool):
    with pytest.raises(JobFailedError) as info:
        pool.run_sync(sleep_job, "not a number", timeout_s=30)
    assert "TypeError" in str(info.value) and "sleep_job" in info.value.remote_traceback


def test_crash_is_reported_and_the_worker_replaced(pool):
    before = set(pool.pids())
    with pytest.raises(WorkerDiedError) as info:
        pool.run_sync(crash_job, timeout_s=30)
    assert info.value.exitcode == 3
    after = set(pool.pids())
    assert len(after) == 2 and info.value.pid not in after and after != before
    assert pool.run_sync(sleep_job, 0.01, timeout_s=30) == 0.01


def test_hang_is_cut_at_the_timeout_and_the_worker_replaced(pool):
    started = time.monotonic()
    with pytest.raises(WorkerTimeoutError) as info:
        pool.run_sync(sleep_job, 60, timeout_s=0.5)
    assert time.monotonic() - started < 5
    assert info.value.pid not in pool.pids() and len(pool.pids()) == 2
    assert pool.stats()["workers_alive"] == 2


def test_worker_killed_while_idle_is_replaced_on_next_use(pool):
    victim = pool.pids()[0]
    os.kill(victim, signal.SIGKILL)
    time.sleep(0.2)
    results = [pool.run_sync(pid_job, timeout_s=30) for _ in range(3)]
    assert victim not in results and victim not in pool.pids()


def test_bounded_queue_refuses_at_once(pool):
    async def main():
        running = [asyncio.ensure_future(pool.run(sleep_job, 0.5, timeout_s=30))
                   for _ in range(pool.capacity)]
        await asyncio.sleep(0.05)
        t0 = time.monotonic()
        with pytest.raises(PoolBusyError):
            await pool.run(sleep_job, 0.5, timeout_s=30)
        assert time.monotonic() - t0 < 0.05
        return await asyncio.gather(*running)

    assert asyncio.run(main()) == [0.5] * pool.capacity
    assert pool.stats()["busy"] == 0 and pool.stats()["queued"] == 0


def test_stop_ends_every_worker():
    p = WorkerPool(2, 0, warm=False).start()
    pids = p.pids()
    p.stop()
    for pid in pids:
        with pytest.raises((ProcessLookupError, ChildProcessError)):
            os.kill(pid, 0)
            os.waitpid(pid, os.WNOHANG)
    with pytest.raises(PoolClosedError):
        p.run_sync(pid_job, timeout_s=5)


def test_settings_come_from_mmplan_environment(monkeypatch):
    monkeypatch.setenv("MMPLAN_PORT", "9123")
    monkeypatch.setenv("MMPLAN_WORKERS", "3")
    monkeypatch.setenv("MMPLAN_CORS_ORIGINS", '["http://robot-pc:3000"]')
    s = Settings()
    assert s.port == 9123 and s.workers == 3 and s.cors_origins == ["http://robot-pc:3000"]
    assert s.host == "127.0.0.1" and s.max_samples == 20000
    monkeypatch.delenv("MMPLAN_CORS_ORIGINS")
    assert Settings().cors_origins == []
