"""The running service (`mmplan serve`, two solver workers) under a burst of concurrent plan
requests and under faults, over real HTTP on loopback. CI-sized runs of bench/load.py's
functions; `python -m bench.load` makes the full run (500 requests) with exact figures.

Time assertions carry margins for a shared 2-core machine; what they guard against is of
another order (a solve on the event loop makes /health wait for seconds)."""

from __future__ import annotations

import pytest

from bench.load import run_budget, run_kill_fault, run_load
from bench.service import start_service, stop_service


@pytest.fixture(scope="module")
def svc(tmp_path_factory):
    # Compiled stage functions, as the service runs by default (the tests' own default is
    # off): the budget is checked once an Ipopt iteration, and uncompiled an iteration at
    # 2400 samples took ~1.1 s on a 2-core AMD EPYC (a 2 s budget ended at 2.5 s; compiled
    # 1.65-1.71 s, the compile ~30 s once into the disk cache).
    s = start_service(tmp_path_factory.mktemp("load") / "server.log", workers=2,
                      MMPLAN_RETRY_AFTER_S="1", MMPLAN_LOG_LEVEL="warning",
                      MMPLAN_COMPILE="sync")
    yield s
    stop_service(s)


def test_burst_of_50_concurrent_plans_answers_200_or_503_and_health_stays_fast(svc):
    res = run_load(svc.url, svc.proc.pid, n_requests=100, concurrency=50,
                   checkpoint=50, warmup=4, time_limit_s=180)
    h = res["health"]
    print(f"\n{res['requests']} requests from 50 clients in {res['wall_s']} s: "
          f"{res['by_http_status']}; /health x{h['count']}: median {h['median_ms']} ms, "
          f"p99 {h['p99_ms']} ms, max {h['max_ms']} ms; RSS after warm-up "
          f"{res['rss_after_warmup']['total_mib']} MiB, after "
          f"{res['rss_after']['total_mib']} MiB")
    assert res["requests"] == 100
    assert res["unexpected"] == [], res["unexpected"]
    assert res["busy_without_retry_after"] == 0
    # capacity is 2 workers + 8 queued: at least the first ten of the burst get their plan
    assert res["by_http_status"].get("200", 0) >= 10
    assert res["by_http_status"].get("503", 0) >= 1, "the burst never filled the queue"
    assert h["error_count"] == 0, h["errors"]
    assert h["count"] >= 20
    assert h["median_ms"] < 50 and h["p95_ms"] < 150 and h["p99_ms"] < 400, h
    # a leak of the order of the requests (a plan is ~10 kB of JSON, a built NLP ~100 MB)
    assert res["rss_growth_after_warmup_mib"] < 40, res["rss_series"]


def test_sigkill_mid_solve_gives_that_request_a_clean_500_and_the_pool_recovers(svc):
    res = run_kill_fault(svc.url, svc.proc.pid)
    print(f"\nkilled worker {res['killed_pid']}: {res['answers']}; replaced after "
          f"{res['worker_replaced_after_s']} s; next request {res['next_request']}")
    died, other = sorted(res["answers"], key=lambda a: a["http"] != 500)
    assert died["http"] == 500 and died["status"] == "worker_died"
    assert "SIGKILL" in died["message"] and "replaced" in died["message"]
    assert "Traceback" not in died["message"]
    assert other["http"] == 200 and other["status"] in ("solved", "solved_acceptable")
    assert res["worker_replaced_after_s"] is not None and res["worker_replaced_after_s"] < 30
    assert res["killed_pid"] not in res["workers_after"] and len(res["workers_after"]) == 2
    assert res["next_request"]["http"] == 200
    assert res["health_after"]["status"] == "ok" and res["health_after"]["workers_alive"] == 2


def test_solve_over_its_budget_stops_within_10_percent_and_says_so(svc):
    # 2400 samples need ~3 s here (coarse-to-fine); a 2 s budget stops them (the NLPs of
    # every level are built beforehand)
    res = run_budget(svc.url, [2.0], n_samples=2400)
    (run,) = res["runs"]
    print(f"\nbudget {run['budget_s']} s: {run['status']} after {run['solve_time_s']:.3f} s "
          f"({run['over_budget_pct']:+.1f}%), request {run['request_wall_s']} s")
    assert run["http"] == 422 and run["status"] == "time_limit"
    assert "time budget of 2 s" in run["message"]
    assert run["build_time_s"] == 0.0
    assert run["solve_time_s"] <= 1.10 * run["budget_s"]
    # what the client waits: the solve plus packing and HTTP
    assert run["request_wall_s"] <= 1.10 * run["budget_s"] + 0.5
