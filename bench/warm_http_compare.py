"""Warm and cold layers over HTTP on several code trees at once, requests alternated.

    python -m bench.warm_http_compare --out bench/results/warm_http_compare.json \\
        before=/tmp/tree_a after=/tmp/tree_b 'tuned=/tmp/tree_b;XPROP=1;PYTHONPATH=/x:/tmp/tree_b'

Each ``name=TREE`` (a checkout or ``git archive`` export; ``;KEY=VALUE`` adds environment
variables to that service) gets its own ``mmplan serve`` (2 workers, started from the tree, its
``PYTHONPATH`` the tree unless given). Then, as ``bench.warm_http`` does, the seed ellipse at
100 samples layer by layer, 1 cm higher each time, cold and warm; but layer by layer every
service in turn, so that the shared machine's changing load falls on all of them alike and their
differences are the code's. Rows and medians as ``bench.warm_http``'s (phases included).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import httpx

import bench.service as service
from bench.warm_http import _post, _request, _row, add_server_side, server_durations_s


def _parse(spec: str) -> tuple[str, Path, dict[str, str]]:
    head, *extra = spec.split(";")
    name, tree = head.split("=", 1)
    env = dict(kv.split("=", 1) for kv in extra)
    return name, Path(tree).resolve(), env


def _start(tree: Path, env: dict[str, str], log: Path) -> service.Service:
    # start_service runs `python -m app.cli serve` in service.ROOT: this tree's, not ours.
    service.ROOT = tree
    full = {"PYTHONPATH": str(tree), "MMPLAN_COMPILE": os.environ.get("MMPLAN_COMPILE", "sync"),
            **env}
    return service.start_service(log, workers=2, **full)


def _warm_up(client: httpx.Client, url: str, collision: bool) -> str:
    """Both workers build the cold and the warm NLP; the plan id to warm-start layer 1 from."""
    plan_id = ""
    for _ in range(2):
        first, _ = _post(client, url, _request(100, 0, collision))
        plan_id = first["plan_id"]
    for _ in range(3):
        _post(client, url, {**_request(100, 0, collision), "warm_start_plan_id": plan_id})
    return plan_id


def compare(services: dict[str, service.Service], layers: int, collision: bool
            ) -> dict[str, Any]:
    clients = {n: httpx.Client() for n in services}
    try:
        previous = {n: _warm_up(clients[n], s.url, collision) for n, s in services.items()}
        out = {n: {"samples": 100, "collision": collision, "layers": [], "median": {}}
               for n in services}
        for layer in range(1, layers + 1):
            body = _request(100, layer, collision)
            for n, s in services.items():
                cold, cold_wall = _post(clients[n], s.url, body)
                warm, warm_wall = _post(clients[n], s.url,
                                        {**body, "warm_start_plan_id": previous[n]})
                previous[n] = warm["plan_id"]
                out[n]["layers"].append({"layer": layer, "cold": _row(cold, cold_wall),
                                         "warm": _row(warm, warm_wall)})
        return out
    finally:
        for c in clients.values():
            c.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench/results/warm_http_compare.json"))
    ap.add_argument("--layers", type=int, default=8)
    ap.add_argument("--collision", default="on,off")
    ap.add_argument("trees", nargs="+", help="name=TREE[;KEY=VALUE...]")
    args = ap.parse_args(argv)
    specs = [_parse(s) for s in args.trees]
    logs = {name: args.out.with_suffix(f".{name}.server.log") for name, _, _ in specs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()
    services: dict[str, service.Service] = {}
    results: dict[str, Any] = {}
    try:
        for name, tree, env in specs:
            services[name] = _start(tree, env, logs[name])
        for collision in (c == "on" for c in args.collision.split(",")):
            results["on" if collision else "off"] = compare(services, args.layers, collision)
    finally:
        for s in services.values():
            service.stop_service(s)
    for name in services:
        durations = server_durations_s(logs[name])
        for by_name in results.values():
            add_server_side(by_name[name], durations)
    for coll, by_name in results.items():
        for name, res in by_name.items():
            for mode in ("cold", "warm"):
                m = res["median"][mode]
                print(f"collision {coll} {name} {mode}: wall {m['wall_s'] * 1e3:.0f} ms = guess "
                      f"{m['guess_time_s'] * 1e3:.0f} + Ipopt {m['ipopt_s'] * 1e3:.0f} "
                      f"({m['iterations']:.0f} it, {m['ipopt_ms_per_iteration']:.1f} ms/it) + "
                      f"planner fixed {m['planner_fixed_s'] * 1e3:.0f} + server "
                      f"{m['server_outside_s'] * 1e3:.0f} + client "
                      f"{m['client_side_s'] * 1e3:.0f}", file=sys.stderr)
    args.out.write_text(json.dumps({
        "load_average_before": load_before, "load_average_after": os.getloadavg(),
        "trees": {name: {"tree": str(tree), "env": env} for name, tree, env in specs},
        "results": results}, indent=1))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
