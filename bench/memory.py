"""Memory of the service's solver workers over many requests of varied sizes, over loopback.

    python -m bench.memory --out bench/results/memory.json [--requests 1000] [--workers 2]
                           [--concurrency 4] [--time-limit 600]

It starts its own ``mmplan serve`` (:mod:`bench.service`, default settings but for the
workers) and posts ``--requests`` plan requests from ``--concurrency`` clients, few enough that
nothing waits for a 503. The requests (seeded) are straight tool lines of 11 to 59 samples
(25 sample counts), half of them with collision avoidance off, so the workers build and evict
many NLPs (50 structures; each worker caches 16); about one in five a warm re-plan naming a
recent plan of its shape in ``warm_start_plan_id``; and one in 200 the seed's ellipse at 1600
samples (coarse-to-fine: the largest arrays of the run). The resident memory (VmRSS, /proc)
of the server and of each worker is read before the first request and after every
``--checkpoint`` answers; each worker's peak (VmHWM) at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from bench.load import memory, percentiles, worker_pids
from bench.service import start_service, stop_service

SIZES = tuple(11 + 2 * k for k in range(25))  # samples per request: 11 .. 59
LONG_SAMPLES = 1600
WARM_SHARE = 0.2
LONG_EVERY = 200


def line_request(index: int, n_samples: int, collision: bool) -> dict[str, Any]:
    """A reachable straight line (world frame, tool z along +y), 0.15 s between samples,
    a little different for every index."""
    rng = np.random.default_rng(index)
    start = np.array([0.6, 0.4, 1.2]) + rng.uniform(-0.05, 0.05, 3)
    end = start + np.array([0.3, 0.1, 0.1]) + rng.uniform(-0.05, 0.05, 3)
    t = np.linspace(0.0, 0.15 * (n_samples - 1), n_samples)
    p = start + (t / t[-1])[:, None] * (end - start)
    q = np.tile([0.0, 0.7071067811865476, 0.7071067811865476, 0.0], (n_samples, 1))
    body: dict[str, Any] = {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                                           "orientations": q.tolist()}, "max_solve_time_s": 60}
    if not collision:
        body["collision"] = {"enabled": False}
    return body


def long_request() -> dict[str, Any]:
    """The seed's ellipse at 1600 samples, cyclic, collision avoidance off (the largest
    request of the run)."""
    from solver.trajectories import ellipse

    t, p, o = ellipse(n_samples=LONG_SAMPLES)
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()}, "cyclic": True,
            "collision": {"enabled": False}, "max_solve_time_s": 60}


def schedule(n_requests: int, seed: int = 0) -> list[tuple[str, int, bool]]:
    """(kind, samples, collision) per request: kind "cold", "warm" or "long"."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_requests):
        if i % LONG_EVERY == LONG_EVERY - 1:
            out.append(("long", LONG_SAMPLES, False))
        else:
            kind = "warm" if rng.random() < WARM_SHARE else "cold"
            out.append((kind, int(rng.choice(SIZES)), bool(rng.random() < 0.5)))
    return out


def _peak_mib(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


async def _run(url: str, server_pid: int, plan: list[tuple[str, int, bool]], concurrency: int,
               checkpoint: int, deadline: float) -> dict[str, Any]:
    answers: list[dict[str, Any]] = []
    rss: list[dict[str, Any]] = [{"answers": 0, **memory(server_pid)}]
    last_plan_id: dict[tuple[int, bool], str] = {}  # shape -> its most recent plan_id
    issued = 0
    headers = {"content-type": "application/json"}
    limits = httpx.Limits(max_connections=concurrency, keepalive_expiry=2.0)

    async def client(c: httpx.AsyncClient) -> None:
        nonlocal issued
        while issued < len(plan) and time.monotonic() < deadline:
            index = issued
            issued += 1
            kind, n, collision = plan[index]
            body = long_request() if kind == "long" else line_request(index, n, collision)
            warm_id = last_plan_id.get((n, collision)) if kind == "warm" else None
            if warm_id is not None:
                body["warm_start_plan_id"] = warm_id
            t0 = time.perf_counter()
            try:
                r = await c.post(url + "/plan", content=json.dumps(body), headers=headers)
                status, data = r.status_code, (r.json() if r.content else {})
            except httpx.HTTPError as exc:
                status, data = 0, {"status": repr(exc)}
            if status == 200 and data.get("plan_id"):
                last_plan_id[(n, collision)] = data["plan_id"]
            answers.append({"i": index, "kind": kind, "samples": n, "collision": collision,
                            "http": status,
                            "status": data.get("status"),
                            "warm_started": bool(warm_id) and "warm-started" in str(
                                data.get("message", "")),
                            "latency_ms": round(1e3 * (time.perf_counter() - t0), 1)})
            if len(answers) % checkpoint == 0:
                rss.append({"answers": len(answers), **memory(server_pid)})

    async with httpx.AsyncClient(timeout=300, limits=limits) as c:
        await asyncio.gather(*(client(c) for _ in range(concurrency)))
    return {"answers": answers, "rss": rss}


def run_memory(url: str, server_pid: int, n_requests: int = 1000, concurrency: int = 4,
               checkpoint: int = 50, time_limit_s: float = 600.0) -> dict[str, Any]:
    """The run of the module docstring against a service already running at ``url``."""
    t0 = time.monotonic()
    out = asyncio.run(_run(url, server_pid, schedule(n_requests), concurrency, checkpoint,
                           t0 + time_limit_s))
    wall = time.monotonic() - t0
    answers, series = out["answers"], out["rss"]
    by_http: dict[str, int] = {}
    for a in answers:
        by_http[str(a["http"])] = by_http.get(str(a["http"]), 0) + 1

    def at(n: int) -> dict[str, Any] | None:
        return next((r for r in series if r["answers"] >= n), None)

    return {
        "requests": len(answers), "concurrency": concurrency, "wall_s": round(wall, 1),
        "by_http_status": by_http,
        "by_kind": {k: sum(1 for a in answers if a["kind"] == k) for k in ("cold", "warm",
                                                                             "long")},
        "warm_started": sum(1 for a in answers if a["warm_started"]),
        "latency_ms": {k: percentiles([a["latency_ms"] for a in answers
                                       if a["kind"] == k and a["http"] == 200])
                       for k in ("cold", "warm", "long")},
        "rss_start": series[0], "rss_after_100": at(100), "rss_after_500": at(500),
        "rss_after_1000": at(1000), "rss_series": series,
        "worker_peak_mib": {str(p): _peak_mib(p) for p in worker_pids(server_pid)},
        "not_200": [a for a in answers if a["http"] != 200][:20],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bench/results/memory.json")
    ap.add_argument("--requests", type=int, default=1000)
    ap.add_argument("--concurrency", type=int, default=4)
    ap.add_argument("--checkpoint", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=600.0)
    args = ap.parse_args(argv)
    if args.requests > 5000 or args.concurrency > 50:
        ap.error("bounded benchmark: at most 5000 requests and 50 clients")
    log_path = Path(tempfile.mkdtemp(prefix="mmplan-memory-")) / "server.log"
    print(f"server log: {log_path}", file=sys.stderr)
    service = start_service(log_path, workers=args.workers)
    try:
        report: dict[str, Any] = {
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                        "loadavg_at_start": list(os.getloadavg())},
            "run": run_memory(service.url, service.proc.pid, args.requests, args.concurrency,
                              args.checkpoint, args.time_limit)}
        report["machine"]["loadavg_at_end"] = list(os.getloadavg())
    finally:
        stop_service(service)
    run = report["run"]
    for key in ("rss_start", "rss_after_100", "rss_after_500", "rss_after_1000"):
        r = run[key]
        if r is not None:
            print(f"{key}: total {r['total_mib']} MiB, server {r['server_mib']}, workers "
                  f"{r['workers_mib']}", file=sys.stderr)
    print(f"{run['requests']} requests in {run['wall_s']} s: {run['by_http_status']}",
          file=sys.stderr)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {out}", file=sys.stderr)
    return 0 if run["by_http_status"].get("200", 0) == run["requests"] else 1


if __name__ == "__main__":
    sys.exit(main())
