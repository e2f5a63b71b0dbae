"""Load and fault benchmark of the HTTP service, over loopback only.

    python -m bench.load --out bench/results/load.json [--requests 500] [--concurrency 50]
                         [--workers 2] [--no-faults] [--time-limit 1200]

It starts its own ``mmplan serve`` on a free 127.0.0.1 port (:mod:`bench.service`; or uses
``--url`` of one already running there) and measures

- load: ``--concurrency`` clients post short, reachable plan requests back to back until
  ``--requests`` answers have come; a client that gets 503 waits the Retry-After it was given
  (the benchmark's server sends 1 s) and carries on. Every answer must be 200, or 503 with
  Retry-After. A separate process polls ``/health`` every 50 ms all the while (its latency
  percentiles), and the resident memory of the server and of each of its children (the solver
  workers) is read from /proc after a warm-up and after every ``--checkpoint`` answers;
- faults: a worker killed with SIGKILL while two solves run (the request it ran gets a 500
  worker_died with the reason, the other one its plan, the pool gets a new worker, the next
  request a plan), and solves whose time budget is too short for them (how far past the
  budget they stop, and that they say so);
- a body as large as the default limit lets in: how long /health waits while it is read.

The traffic is bounded: ``--requests`` plan requests, the health polls, a few fault requests,
and the whole run stops at ``--time-limit`` seconds. The tests (tests/app/test_load_faults.py)
call the same functions with smaller numbers.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import platform
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from bench.service import LOOPBACK, start_service, stop_service

# ---------------------------------------------------------------------------- the service


def children(pid: int) -> list[int]:
    """Direct children of ``pid`` (the solver workers and multiprocessing's helper)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # the command name is in parentheses and may hold spaces: fields after the last ')'
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[1]) == pid:
            out.append(int(entry.name))
    return sorted(out)


def worker_pids(server_pid: int) -> list[int]:
    """The solver workers among the server's children (not the resource tracker)."""
    pids = []
    for pid in children(server_pid):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if "resource_tracker" not in cmd:
            pids.append(pid)
    return pids


def rss_mib(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def memory(server_pid: int) -> dict[str, Any]:
    """Resident memory (MiB) of the server process and of its solver workers."""
    server = rss_mib(server_pid) or 0.0
    workers = {str(p): rss_mib(p) or 0.0 for p in worker_pids(server_pid)}
    return {"server_mib": round(server, 1), "workers_mib": {k: round(v, 1)
                                                           for k, v in workers.items()},
            "total_mib": round(server + sum(workers.values()), 1)}


# ---------------------------------------------------------------------------- requests


def plan_request(index: int, n_samples: int = 21) -> dict[str, Any]:
    """A short reachable straight line, a little different for every index (seeded)."""
    rng = np.random.default_rng(index)
    start = np.array([0.6, 0.4, 1.2]) + rng.uniform(-0.05, 0.05, 3)
    end = start + np.array([0.3, 0.1, 0.1]) + rng.uniform(-0.05, 0.05, 3)
    t = np.linspace(0.0, 4.0, n_samples)
    s = (t / t[-1])[:, None]
    p = start + s * (end - start)
    # tool z along world +y, as the seed's trajectories hold it
    q = np.tile([0.0, 0.7071067811865476, 0.7071067811865476, 0.0], (n_samples, 1))
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": q.tolist()}, "max_solve_time_s": 30}


def slow_request(n_samples: int = 300, budget_s: float = 60.0) -> dict[str, Any]:
    """The seed's ellipse at a high sample count: a solve of several seconds."""
    from solver.trajectories import ellipse

    t, p, o = ellipse(n_samples=n_samples)
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()}, "cyclic": True,
            "max_solve_time_s": budget_s}


def percentiles(values_ms: list[float]) -> dict[str, float | int | None]:
    if not values_ms:
        return {"count": 0, "median_ms": None, "p95_ms": None, "p99_ms": None, "max_ms": None}
    a = np.asarray(values_ms)
    return {"count": int(a.size), "median_ms": round(float(np.median(a)), 2),
            "p95_ms": round(float(np.percentile(a, 95)), 2),
            "p99_ms": round(float(np.percentile(a, 99)), 2), "max_ms": round(float(a.max()), 2)}


# ---------------------------------------------------------------------------- /health monitor


def _monitor(url: str, interval_s: float, stop: Any, conn: Any) -> None:
    lat: list[float] = []
    bad: list[str] = []
    with httpx.Client(timeout=10) as c:
        while not stop.is_set():
            t0 = time.perf_counter()
            try:
                r = c.get(url + "/health")
                if r.status_code != 200:
                    bad.append(f"HTTP {r.status_code}")
            except httpx.HTTPError as exc:
                bad.append(repr(exc))
            lat.append(1e3 * (time.perf_counter() - t0))
            time.sleep(interval_s)
    conn.send((lat, bad))
    conn.close()


class HealthMonitor:
    """Polls /health from its own process, so the load generator's work does not show up in
    the latencies."""

    def __init__(self, url: str, interval_s: float = 0.05) -> None:
        ctx = mp.get_context("spawn")
        self._stop = ctx.Event()
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_monitor, args=(url, interval_s, self._stop, send),
                                 daemon=True)
        self._proc.start()
        send.close()

    def stop(self) -> dict[str, Any]:
        self._stop.set()
        lat, bad = self._recv.recv() if self._recv.poll(30) else ([], ["no report"])
        self._proc.join(10)
        return {**percentiles(lat), "errors": bad[:20], "error_count": len(bad)}


# ---------------------------------------------------------------------------- load


async def _load(url: str, server_pid: int, n_requests: int, concurrency: int,
                checkpoint: int, deadline: float, retry_cap_s: float) -> dict[str, Any]:
    answers: list[dict[str, Any]] = []
    rss: list[dict[str, Any]] = []
    issued = 0
    # Idle pooled connections expire before uvicorn's keep-alive timeout (5 s) closes them
    # from its side: a request sent on a connection the server is closing gets no answer.
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency,
                          keepalive_expiry=2.0)

    # Encoded up front: the clients share the machine with the service and should cost it
    # as little CPU as they can.
    bodies = [json.dumps(plan_request(i)).encode() for i in range(n_requests)]
    headers = {"content-type": "application/json"}

    async def client(c: httpx.AsyncClient) -> None:
        nonlocal issued
        while issued < n_requests and time.monotonic() < deadline:
            index = issued
            issued += 1
            t0 = time.perf_counter()
            try:
                r = await c.post(url + "/plan", content=bodies[index], headers=headers)
                status, retry = r.status_code, r.headers.get("retry-after")
                body_status = r.json().get("status") if r.content else None
            except httpx.HTTPError as exc:
                status, retry, body_status = 0, None, repr(exc)
            answers.append({"i": index, "http": status, "status": body_status,
                            "retry_after": retry,
                            "latency_ms": round(1e3 * (time.perf_counter() - t0), 1)})
            if len(answers) % checkpoint == 0:
                rss.append({"answers": len(answers), **memory(server_pid)})
            if status == 503:
                await asyncio.sleep(min(float(retry or 1), retry_cap_s))

    async with httpx.AsyncClient(timeout=300, limits=limits) as c:
        await asyncio.gather(*(client(c) for _ in range(concurrency)))
    return {"answers": answers, "rss": rss}


def run_load(url: str, server_pid: int, n_requests: int = 500, concurrency: int = 50,
             checkpoint: int = 50, warmup: int = 8, time_limit_s: float = 900.0,
             retry_cap_s: float = 5.0) -> dict[str, Any]:
    """``n_requests`` plan requests from ``concurrency`` clients, /health polled throughout."""
    started = time.monotonic()
    rss_cold = memory(server_pid)
    # Warm-up: every worker builds the NLP of the request's structure once.
    with httpx.Client(timeout=300) as c:
        threads = [threading.Thread(target=c.post, args=(url + "/plan",),
                                    kwargs={"json": plan_request(10_000 + k)})
                   for k in range(warmup)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    rss_warm = memory(server_pid)
    monitor = HealthMonitor(url)
    t0 = time.monotonic()
    out = asyncio.run(_load(url, server_pid, n_requests, concurrency, checkpoint,
                            started + time_limit_s, retry_cap_s))
    wall = time.monotonic() - t0
    health = monitor.stop()
    answers = out["answers"]
    by_http: dict[str, int] = {}
    for a in answers:
        by_http[str(a["http"])] = by_http.get(str(a["http"]), 0) + 1
    ok = [a for a in answers if a["http"] == 200]
    busy = [a for a in answers if a["http"] == 503]
    unexpected = [a for a in answers if a["http"] not in (200, 503)]
    rss_end = memory(server_pid)
    series = out["rss"]
    half = next((r for r in series if r["answers"] >= len(answers) // 2), None)
    return {
        "requests": len(answers),
        "concurrency": concurrency,
        "wall_s": round(wall, 2),
        "by_http_status": by_http,
        "unexpected": unexpected[:20],
        "busy_without_retry_after": sum(1 for a in busy if not a["retry_after"]),
        "plan_latency": percentiles([a["latency_ms"] for a in ok]),
        "busy_latency": percentiles([a["latency_ms"] for a in busy]),
        "plans_per_s": round(len(ok) / wall, 2) if wall > 0 else None,
        "health": health,
        "rss_cold": rss_cold,
        "rss_after_warmup": rss_warm,
        "rss_at_half": half,
        "rss_after": rss_end,
        "rss_series": series,
        "rss_growth_second_half_mib": (round(rss_end["total_mib"] - half["total_mib"], 1)
                                       if half else None),
        "rss_growth_after_warmup_mib": round(rss_end["total_mib"] - rss_warm["total_mib"], 1),
    }


# ---------------------------------------------------------------------------- faults


def _health(url: str) -> dict[str, Any]:
    return httpx.get(url + "/health", timeout=10).json()


def run_kill_fault(url: str, server_pid: int, n_samples: int = 300) -> dict[str, Any]:
    """Two slow solves on two workers; one worker gets SIGKILL in the middle of its solve."""
    before = set(worker_pids(server_pid))
    req = slow_request(n_samples)
    results: list[httpx.Response | Exception] = [None, None]  # type: ignore[list-item]

    def post(k: int) -> None:
        try:
            results[k] = httpx.post(url + "/plan", json=req, timeout=300)
        except httpx.HTTPError as exc:
            results[k] = exc

    threads = [threading.Thread(target=post, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    end = time.monotonic() + 60
    while _health(url)["busy"] < 2:
        if time.monotonic() > end:
            raise RuntimeError("the two solves never ran at once")
        time.sleep(0.02)
    time.sleep(0.5)
    victim = sorted(before)[0]
    os.kill(victim, signal.SIGKILL)
    killed_at = time.monotonic()
    replaced_after = None
    while time.monotonic() - killed_at < 60:
        h = _health(url)
        pids = set(worker_pids(server_pid))
        if victim not in pids and h["workers_alive"] == h["workers"]:
            replaced_after = time.monotonic() - killed_at
            break
        time.sleep(0.02)
    for th in threads:
        th.join(300)
    answers = []
    for r in results:
        if isinstance(r, httpx.Response):
            body = r.json()
            answers.append({"http": r.status_code, "status": body.get("status"),
                            "message": body.get("message")})
        else:
            answers.append({"http": None, "status": "client_error", "message": repr(r)})
    t0 = time.monotonic()
    nxt = httpx.post(url + "/plan", json=plan_request(99_999), timeout=300)
    return {
        "killed_pid": victim,
        "answers": sorted(answers, key=lambda a: a["http"] or 0),
        "worker_replaced_after_s": None if replaced_after is None else round(replaced_after, 3),
        "workers_after": sorted(worker_pids(server_pid)),
        "next_request": {"http": nxt.status_code, "status": nxt.json().get("status"),
                         "wall_s": round(time.monotonic() - t0, 2)},
        "health_after": _health(url),
    }


def run_budget(url: str, budgets_s: list[float], n_samples: int = 2400, workers: int = 2,
               full: bool = False, repeats: int = 1) -> dict[str, Any]:
    """Solves whose budget is too short for them: where they stop and what they say.

    The budget is the planner's (guess and solve); the one-time NLP build of a new request
    structure is not part of solve_time_s, so every worker builds it first (the same request
    with a generous budget, which builds the NLP of every coarse-to-fine level) and the
    budgets are measured on built NLPs. With ``full`` the same request
    also runs with a generous budget, to show how long it really needs. The initial guess
    (part of the budget) cannot be interrupted: a budget shorter than it is overrun."""
    req = slow_request(n_samples)
    out: list[dict[str, Any]] = []
    warm = {**req, "max_solve_time_s": 60.0}
    threads = [threading.Thread(target=httpx.post, args=(url + "/plan",),
                                kwargs={"json": warm, "timeout": 600}) for _ in range(workers)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    with httpx.Client(timeout=600) as c:
        for budget in [*budgets_s * repeats, *([120.0] if full else [])]:
            req["max_solve_time_s"] = budget
            t0 = time.monotonic()
            r = c.post(url + "/plan", json=req)
            wall = time.monotonic() - t0
            body = r.json()
            solver = body.get("solver") or {}
            solve = solver.get("solve_time_s")
            out.append({
                "budget_s": budget, "http": r.status_code, "status": body.get("status"),
                "message": body.get("message"), "solve_time_s": solve,
                "build_time_s": solver.get("build_time_s"),
                "guess_time_s": solver.get("guess_time_s"),
                "iterations": solver.get("iterations"),
                "over_budget_pct": (None if solve is None
                                    else round(100.0 * (solve - budget) / budget, 1)),
                "request_wall_s": round(wall, 3),
            })
    summary = {}
    for budget in budgets_s:
        over = [r["over_budget_pct"] for r in out
                if r["budget_s"] == budget and r["over_budget_pct"] is not None]
        summary[f"{budget:g}"] = {"runs": len(over), "time_limit": sum(
            1 for r in out if r["budget_s"] == budget and r["status"] == "time_limit"),
            "over_budget_pct_max": max(over) if over else None,
            "over_budget_pct_median": float(np.median(over)) if over else None}
    return {"samples": n_samples, "summary": summary, "runs": out}


def run_big_body(url: str, rows: int = 1_000_000) -> dict[str, Any]:
    """/health while the largest body the default limit lets in (1e6 position rows, ~8 MB
    of JSON) is read and refused: reading JSON holds the event loop, this measures how long."""
    raw = (b'{"trajectory": {"times": [0, 1, 2], "positions": [' +
           b",".join([b"[0,0,0]"] * rows) + b"]}}")
    monitor = HealthMonitor(url, interval_s=0.01)
    time.sleep(0.5)
    t0 = time.monotonic()
    r = httpx.post(url + "/plan", content=raw, headers={"content-type": "application/json"},
                   timeout=120)
    wall = time.monotonic() - t0
    time.sleep(0.5)
    health = monitor.stop()
    return {"body_bytes": len(raw), "http": r.status_code, "status": r.json().get("status"),
            "request_wall_s": round(wall, 3), "health_during": health}


# ---------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bench/results/load.json")
    ap.add_argument("--url", help="a service already running on 127.0.0.1 (its pid: --pid)")
    ap.add_argument("--pid", type=int, help="the pid of the --url service (for RSS, faults)")
    ap.add_argument("--requests", type=int, default=500)
    ap.add_argument("--concurrency", type=int, default=50)
    ap.add_argument("--checkpoint", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-faults", action="store_true")
    ap.add_argument("--budgets", default="0.5,1,2", help="time budgets (s) of the overrun test")
    ap.add_argument("--budget-repeats", type=int, default=3)
    ap.add_argument("--time-limit", type=float, default=1200.0, help="stop the load after this")
    args = ap.parse_args(argv)
    if args.requests > 5000 or args.concurrency > 200:
        ap.error("bounded benchmark: at most 5000 requests and 200 clients")
    service = None
    if args.url:
        if not args.url.startswith(f"http://{LOOPBACK}:") or args.pid is None:
            ap.error(f"--url must be http://{LOOPBACK}:PORT and --pid given")
        url, pid = args.url, args.pid
    else:
        log_path = Path(tempfile.mkdtemp(prefix="mmplan-load-")) / "server.log"
        print(f"server log: {log_path}", file=sys.stderr)
        service = start_service(log_path, workers=args.workers, MMPLAN_RETRY_AFTER_S="1",
                                MMPLAN_LOG_LEVEL="warning")
        url, pid = service.url, service.proc.pid
    try:
        health = _health(url)
        report: dict[str, Any] = {
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                        "platform": platform.platform(),
                        "loadavg_at_start": list(os.getloadavg())},
            "service": {"workers": health["workers"], "capacity": health["capacity"],
                        "retry_after_s": 1 if service is not None else None},
        }
        print(f"load: {args.requests} requests, {args.concurrency} clients -> {url}",
              file=sys.stderr, flush=True)
        report["load"] = run_load(url, pid, args.requests, args.concurrency, args.checkpoint,
                                  time_limit_s=args.time_limit)
        ld = report["load"]
        print(f"  {ld['by_http_status']} in {ld['wall_s']} s; /health p99 "
              f"{ld['health']['p99_ms']} ms; RSS {ld['rss_after_warmup']['total_mib']} -> "
              f"{ld['rss_after']['total_mib']} MiB", file=sys.stderr, flush=True)
        if not args.no_faults:
            print("faults: SIGKILL mid-solve, budget overruns", file=sys.stderr, flush=True)
            report["kill"] = run_kill_fault(url, pid)
            report["budget"] = run_budget(url, [float(b) for b in args.budgets.split(",")],
                                          workers=health["workers"], full=True,
                                          repeats=args.budget_repeats)
            report["big_body"] = run_big_body(url)
        report["machine"]["loadavg_at_end"] = list(os.getloadavg())
    finally:
        if service is not None:
            stop_service(service)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {out}", file=sys.stderr)
    ld = report["load"]
    ok = (not ld["unexpected"] and ld["busy_without_retry_after"] == 0
          and ld["requests"] == args.requests)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
