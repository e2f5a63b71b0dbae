"""Warm re-plans over HTTP: printing layer after layer, each from the previous layer's plan.

    python -m bench.warm_http --out bench/results/warm_http.json [--layers 8] [--workers 2]
                              [--sizes 100,1600] [--collision on,off]

It starts its own ``mmplan serve`` on a free loopback port and plans the seed's ellipse (cyclic,
full orientation) at each of ``--sizes`` samples, with collision avoidance on (the default)
and off, ``--layers`` times, each layer the same path nudged 1 cm up from the one before: once
cold (no ``warm_start_plan_id``) and once warm (each layer naming the previous layer's
``plan_id``). The first layer of each case is planned before timing so both workers have
built its NLPs. Requests go over one kept-alive connection, as a robot PC's client would.
Per layer it records the request's wall time and its phases: the planner's ``solve_time_s``
split into the initial guess, the time inside Ipopt (the attempts' ``ipopt_s``; also per
iteration) and the planner's fixed costs (bounds, the result's checks, the dense metrics); the
server's own duration of the request (its log line, found by the answer's X-Request-ID) less
the plan, i.e. the answer's packing, the pipe to the worker and FastAPI; and the client's side
(wall time less the server's: loopback HTTP and httpx). ``outside_planner_s`` is the wall time
less build and plan time, both sides together. The JSON has every row and the medians. Cold
and warm alternate layer by layer, so their ratio compares like with like.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx

from bench.robustness import git_state
from bench.service import start_service, stop_service
from solver.trajectories import ellipse

LAYER_M = 0.01


def _request(n_samples: int, layer: int, collision: bool = True) -> dict[str, Any]:
    t, p, o = ellipse(n_samples=n_samples)
    p = p.copy()
    p[:, 2] += LAYER_M * layer
    body: dict[str, Any] = {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                                           "orientations": o.tolist()},
                            "cyclic": True}
    if not collision:
        body["collision"] = {"enabled": False}
    return body


PHASES = ("wall_s", "solve_time_s", "build_time_s", "guess_time_s", "ipopt_s",
          "ipopt_ms_per_iteration", "planner_fixed_s", "server_outside_s", "client_side_s",
          "iterations", "outside_planner_s")


def _post(client: httpx.Client, url: str, body: dict[str, Any]
          ) -> tuple[dict[str, Any], float]:
    t0 = time.perf_counter()
    r = client.post(url + "/plan", json=body, timeout=600)
    wall = time.perf_counter() - t0
    out = r.json()
    if r.status_code != 200:
        raise RuntimeError(f"plan failed: {r.status_code} {out.get('message')}")
    out["_request_id"] = r.headers.get("x-request-id", "")
    return out, wall


def _row(answer: dict[str, Any], wall_s: float) -> dict[str, Any]:
    solver = answer["solver"]
    ipopt_s = sum(a.get("ipopt_s", 0.0) for a in solver["attempts"])
    return {"wall_s": wall_s, "solve_time_s": solver["solve_time_s"],
            "build_time_s": solver["build_time_s"], "guess_time_s": solver["guess_time_s"],
            "ipopt_s": ipopt_s,
            "ipopt_ms_per_iteration": 1e3 * ipopt_s / max(solver["iterations"], 1),
            "planner_fixed_s": solver["solve_time_s"] - solver["guess_time_s"] - ipopt_s,
            "iterations": solver["iterations"],
            "outside_planner_s": wall_s - solver["solve_time_s"] - solver["build_time_s"],
            "warm_started": "warm-started" in answer["message"],
            "max_position_error_m": answer["metrics"]["position_error_norm_max_m"],
            "request_id": answer["_request_id"]}


def server_durations_s(log_path: Path) -> dict[str, float]:
    """Each request's duration (s) as the server logged it, by request id."""
    out = {}
    for line in log_path.read_text(errors="replace").splitlines():
        rid = re.search(r"request_id=(\w+)", line)
        dur = re.search(r"duration_ms=([\d.]+)", line)
        if rid and dur:
            out[rid.group(1)] = float(dur.group(1)) * 1e-3
    return out


def add_server_side(result: dict[str, Any], durations: dict[str, float]) -> None:
    """Split each row's time outside the planner into the server's and the client's side,
    then (re)compute the medians."""
    rows = result["layers"]
    for r in rows:
        for mode in ("cold", "warm"):
            row = r[mode]
            server = durations.get(row["request_id"], float("nan"))
            row["server_s"] = server
            row["server_outside_s"] = server - row["solve_time_s"] - row["build_time_s"]
            row["client_side_s"] = row["wall_s"] - server
    for mode in ("cold", "warm"):
        result["median"][mode] = {k: statistics.median(r[mode][k] for r in rows)
                                  for k in PHASES}


def run_layers(url: str, n_samples: int, layers: int, collision: bool = True
               ) -> dict[str, Any]:
    # Two at once, so that each worker builds this shape's NLPs before the timed layers.
    with ThreadPoolExecutor(2) as pool, httpx.Client() as c0, httpx.Client() as c1:
        first, _ = list(pool.map(lambda c: _post(c, url, _request(n_samples, 0, collision)),
                                 (c0, c1)))[0]
    previous = first["plan_id"]
    rows = []
    with httpx.Client() as client:
        # the warm start NLP of each worker: built before the timed layers
        for _ in range(2):
            warm, _ = _post(client, url, {**_request(n_samples, 0, collision),
                                          "warm_start_plan_id": previous})
        for layer in range(1, layers + 1):
            body = _request(n_samples, layer, collision)
            cold, cold_wall = _post(client, url, body)
            warm, warm_wall = _post(client, url, {**body, "warm_start_plan_id": previous})
            previous = warm["plan_id"]
            rows.append({"layer": layer, "cold": _row(cold, cold_wall),
                         "warm": _row(warm, warm_wall)})
    summary: dict[str, Any] = {}
    for mode in ("cold", "warm"):
        summary[mode] = {k: statistics.median(r[mode][k] for r in rows)
                         for k in PHASES if k not in ("server_outside_s", "client_side_s")}
    summary["warm_started_layers"] = sum(r["warm"]["warm_started"] for r in rows)
    summary["wall_ratio_cold_over_warm"] = summary["cold"]["wall_s"] / summary["warm"]["wall_s"]
    return {"samples": n_samples, "collision": collision, "layers": rows, "median": summary}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench/results/warm_http.json"))
    ap.add_argument("--layers", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sizes", default="100,1600")
    ap.add_argument("--collision", default="on,off")
    args = ap.parse_args(argv)
    log = Path(args.out).with_suffix(".server.log")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    service = start_service(log, workers=args.workers)
    url = service.url
    load_before = os.getloadavg()
    try:
        results = []
        for collision in (c == "on" for c in args.collision.split(",")):
            for n in (int(s) for s in args.sizes.split(",")):
                res = run_layers(url, n, args.layers, collision)
                m = res["median"]
                print(f"N={n} collision={'on' if collision else 'off'}: cold "
                      f"{m['cold']['wall_s'] * 1e3:.0f} ms ({m['cold']['iterations']} it, "
                      f"outside the planner {m['cold']['outside_planner_s'] * 1e3:.0f} ms), "
                      f"warm {m['warm']['wall_s'] * 1e3:.0f} ms ({m['warm']['iterations']} it, "
                      f"outside {m['warm']['outside_planner_s'] * 1e3:.0f} ms), "
                      f"{m['warm_started_layers']}/{args.layers} layers warm-started",
                      file=sys.stderr)
                results.append(res)
    finally:
        stop_service(service)
    durations = server_durations_s(log)
    for res in results:
        add_server_side(res, durations)
        m = res["median"]
        for mode in ("cold", "warm"):
            p = {k: v * 1e3 for k, v in m[mode].items() if k.endswith("_s")}
            print(f"  N={res['samples']} collision={'on' if res['collision'] else 'off'} "
                  f"{mode}: wall {p['wall_s']:.0f} ms = guess {p['guess_time_s']:.0f} + Ipopt "
                  f"{p['ipopt_s']:.0f} ({m[mode]['iterations']} it, "
                  f"{m[mode]['ipopt_ms_per_iteration']:.1f} ms/it) + planner fixed "
                  f"{p['planner_fixed_s']:.0f} + server {p['server_outside_s']:.0f} + client "
                  f"{p['client_side_s']:.0f} (medians of each)", file=sys.stderr)
    # The machine is shared: the load averages (1, 5, 15 min) say how busy it was.
    args.out.write_text(json.dumps({"machine": {"platform": platform.platform(),
                                                "python": platform.python_version(),
                                                "load_average_before": load_before,
                                                "load_average_after": os.getloadavg()},
                                    **git_state(), "workers": args.workers, "layer_m": LAYER_M,
                                    "sizes": results}, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
