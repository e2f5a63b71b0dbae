"""Warm re-plans over HTTP: printing layer after layer, each from the previous layer's plan.

    python -m bench.warm_http --out bench/results/warm_http.json [--layers 8] [--workers 2]

It starts its own ``mmplan serve`` on a free loopback port and plans the seed's ellipse (cyclic,
full orientation) at 100 and at 1600 samples, ``--layers`` times, each layer the same path
1 cm higher than the one before: once cold (no ``warm_start_plan_id``) and once warm (each
layer naming the previous layer's ``plan_id``). The first layer of each size is planned before
timing so both workers have built its NLP. Per layer it records the request's wall time, the
planner's ``solve_time_s`` and the Ipopt iterations; the JSON has every row and the medians.
Run on an otherwise idle machine: cold and warm alternate layer by layer, so their ratio
compares like with like.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx

from bench.service import start_service, stop_service
from solver.trajectories import ellipse

LAYER_M = 0.01


def _request(n_samples: int, layer: int) -> dict[str, Any]:
    t, p, o = ellipse(n_samples=n_samples)
    p = p.copy()
    p[:, 2] += LAYER_M * layer
    return {"trajectory": {"times": t.tolist(), "positions": p.tolist(),
                           "orientations": o.tolist()},
            "cyclic": True}


def _post(url: str, body: dict[str, Any]) -> tuple[dict[str, Any], float]:
    t0 = time.perf_counter()
    r = httpx.post(url + "/plan", json=body, timeout=600)
    wall = time.perf_counter() - t0
    out = r.json()
    if r.status_code != 200:
        raise RuntimeError(f"plan failed: {r.status_code} {out.get('message')}")
    return out, wall


def run_layers(url: str, n_samples: int, layers: int) -> dict[str, Any]:
    # Two at once, so that each worker builds this shape's NLPs before the timed layers.
    with ThreadPoolExecutor(2) as pool:
        first, _ = list(pool.map(lambda _: _post(url, _request(n_samples, 0)), range(2)))[0]
    previous = first["plan_id"]
    rows = []
    for layer in range(1, layers + 1):
        body = _request(n_samples, layer)
        cold, cold_wall = _post(url, body)
        warm, warm_wall = _post(url, {**body, "warm_start_plan_id": previous})
        previous = warm["plan_id"]
        rows.append({"layer": layer,
                     "cold": {"wall_s": cold_wall, "solve_time_s": cold["solver"]["solve_time_s"],
                              "iterations": cold["solver"]["iterations"]},
                     "warm": {"wall_s": warm_wall, "solve_time_s": warm["solver"]["solve_time_s"],
                              "iterations": warm["solver"]["iterations"],
                              "warm_started": "warm-started" in warm["message"],
                              "max_position_error_m":
                                  warm["metrics"]["position_error_norm_max_m"]}})
    summary = {}
    for mode in ("cold", "warm"):
        summary[mode] = {k: statistics.median(r[mode][k] for r in rows)
                         for k in ("wall_s", "solve_time_s", "iterations")}
    summary["warm_started_layers"] = sum(r["warm"]["warm_started"] for r in rows)
    summary["wall_ratio_cold_over_warm"] = summary["cold"]["wall_s"] / summary["warm"]["wall_s"]
    return {"samples": n_samples, "layers": rows, "median": summary}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench/results/warm_http.json"))
    ap.add_argument("--layers", type=int, default=8)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--sizes", default="100,1600")
    args = ap.parse_args(argv)
    log = Path(args.out).with_suffix(".server.log")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    service = start_service(log, workers=args.workers)
    url = service.url
    try:
        results = []
        for n in (int(s) for s in args.sizes.split(",")):
            res = run_layers(url, n, args.layers)
            m = res["median"]
            print(f"N={n}: cold {m['cold']['wall_s'] * 1e3:.0f} ms ({m['cold']['iterations']} "
                  f"it), warm {m['warm']['wall_s'] * 1e3:.0f} ms ({m['warm']['iterations']} it), "
                  f"{m['warm_started_layers']}/{args.layers} layers warm-started",
                  file=sys.stderr)
            results.append(res)
    finally:
        stop_service(service)
    args.out.write_text(json.dumps({"machine": {"platform": platform.platform(),
                                                "python": platform.python_version()},
                                    "workers": args.workers, "layer_m": LAYER_M,
                                    "sizes": results}, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
