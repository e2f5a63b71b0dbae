"""Progress of long plans: the reporter's rate, the pool passing reports on ahead of the
answer, and the service logging them per request while a plan runs."""

from __future__ import annotations

import json
import re

import httpx
import pytest
from worker_jobs import progress_job, sleep_job

from app import examples
from app.progress import ProgressReporter
from app.workers import WorkerPool
from bench.service import start_service, stop_service


class _Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def test_reporter_sends_at_most_one_report_per_interval():
    clock, sent = _Clock(), []
    hook = ProgressReporter(2.0, budget_s=30.0, send=sent.append, clock=clock)
    for k in range(10):  # 10 iterations over 4.5 s
        clock.now_s += 0.45
        hook(k, 1e-3 * k, seconds_left=30.0 - 0.45 * k)
    # due at 2.0 s (sent at 2.25 s), then 2 s after that one: 4.25 s (sent at 4.5 s)
    assert [r["iteration"] for r in sent] == [4, 9]
    assert sent[0]["iterations"] == 5 and sent[1]["iterations"] == 10
    assert sent[0]["elapsed_s"] == pytest.approx(2.25)
    assert sent[1]["constraint_violation"] == pytest.approx(9e-3)
    assert sent[1]["seconds_left"] == pytest.approx(30.0 - 4.05)
    assert sent[1]["budget_s"] == 30.0


def test_reporter_sends_nothing_for_a_plan_shorter_than_the_interval():
    clock, sent = _Clock(), []
    hook = ProgressReporter(2.0, budget_s=30.0, send=sent.append, clock=clock)
    for k in range(30):
        clock.now_s += 0.05
        hook(k, 0.0)
    assert sent == []


@pytest.fixture(scope="module")
def pool():
    with WorkerPool(1, 0, warm=False) as p:
        yield p


def test_pool_hands_on_each_report_in_order_before_the_answer(pool):
    heard: list[dict] = []
    assert pool.run_sync(progress_job, 5, timeout_s=30, on_progress=heard.append) == 5
    assert heard == [{"index": i} for i in range(5)]


def test_failing_progress_handler_does_not_lose_the_answer(pool):
    def broken(_: dict) -> None:
        raise RuntimeError("log handler down")

    assert pool.run_sync(progress_job, 3, timeout_s=30, on_progress=broken) == 3
    assert pool.run_sync(sleep_job, 0.0, timeout_s=30) == 0.0  # the worker still serves


@pytest.fixture(scope="module")
def chatty_service(tmp_path_factory):
    """A service that logs a plan's progress every 50 ms."""
    svc = start_service(tmp_path_factory.mktemp("progress") / "server.log",
                        MMPLAN_PROGRESS_INTERVAL_S="0.05")
    yield svc
    stop_service(svc)


def _progress_lines(log_text: str, request_id: str) -> list[dict[str, str]]:
    lines = [ln for ln in log_text.splitlines()
             if " mmplan.progress " in ln and "event=plan_progress" in ln
             and f"request_id={request_id} " in ln]
    return [dict(re.findall(r"(\w+)=(\S+)", ln)) for ln in lines]


def test_service_logs_a_plans_progress_under_its_request_id(chatty_service):
    body = json.dumps(examples.example("ellipse"))
    r = httpx.post(chatty_service.url + "/plan", content=body, timeout=120,
                   headers={"Content-Type": "application/json", "X-Request-ID": "progress-1"})
    assert r.status_code == 200
    lines = _progress_lines(chatty_service.log.read_text(), "progress-1")
    assert len(lines) >= 2
    for fields in lines:
        assert {"iteration", "iterations", "constraint_violation", "seconds_left",
                "elapsed_s", "budget_s"} <= fields.keys()
    elapsed = [float(f["elapsed_s"]) for f in lines]
    assert elapsed == sorted(elapsed)
    totals = [int(f["iterations"]) for f in lines]
    solver = r.json()["solver"]
    # The hook also hears each solve's iteration 0.
    assert totals == sorted(totals)
    assert totals[-1] <= solver["iterations"] + len(solver["attempts"])
