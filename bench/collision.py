"""Plan times with collision avoidance on and off, in one process, one request after another.

    python -m bench.collision --out bench/results/collision.json
    python -m bench.collision --repeats 1 --tasks 3 --out /tmp/collision.json   # a smoke run

Requests: the three seed paths (``solver.trajectories.SEED_TRAJECTORIES``: cyclic, 100 samples,
full orientation, exact tracking) and ``--tasks`` generated low and obstacle tasks
(``evaluation.generate``: the ``low_*`` and ``lane_*`` scene kinds, 100 samples over 20 s, fixed
seeds). Each request is planned with ``collision.enabled`` true (the default: the robot's body,
itself, the floor and the task's obstacles, 2 cm) and false (the same request otherwise). The
first plan of each NLP structure pays the one-time build and is not timed; then ``--repeats``
plans each, alternating on and off so drift in the machine's load hits both alike. Plan time
is the result's ``solve_time_s`` (initial guess + Ipopt + result), the median of the repeats;
the ratio is on / off per request, and over the set the ratio of the summed medians.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

from bench.robustness import git_state
from evaluation.generate import generate_case
from solver import PlanningProblem, plan
from solver.problem import Collision
from solver.result import PlanResult
from solver.trajectories import SEED_TRAJECTORIES

GOAL_RATIO = 2.0
TASK_KINDS = ("low_ellipse", "low_fourier", "low_spline", "lane_spline", "lane_loop")


def seed_requests() -> dict[str, PlanningProblem]:
    """The seed's three paths as the planner benchmark plans them (cyclic, 100 samples)."""
    out = {}
    for name, make in SEED_TRAJECTORIES.items():
        t, p, o = make()
        out[f"seed_{name}"] = PlanningProblem(t, p, o, cyclic=True)
    return out


def task_requests(n_tasks: int) -> dict[str, PlanningProblem]:
    """``n_tasks`` generated low and obstacle tasks (100 samples over 20 s, seeds 0, 1, ...)."""
    out = {}
    for i in range(n_tasks):
        kind = TASK_KINDS[i % len(TASK_KINDS)]
        case = generate_case(9_000 + i, kind=kind, n_samples=100, duration_s=20.0,
                             case_id=f"task{i:02d}-{kind}")
        out[case.case_id] = case.problem()
    return out


def _off(problem: PlanningProblem) -> PlanningProblem:
    return replace(problem, collision=Collision(enabled=False))


def _summary(results: list[PlanResult]) -> dict:
    last = results[-1]
    return {"plan_time_median_s": round(statistics.median(r.solve_time_s for r in results), 4),
            "plan_time_min_s": round(min(r.solve_time_s for r in results), 4),
            "iterations": int(last.iterations), "status": last.status.value,
            "success_rate": sum(r.success for r in results) / len(results),
            "clearance_min_m": (last.metrics.clearance_min_m if last.has_trajectory else None),
            "clearance_pair": (last.metrics.clearance_pair if last.has_trajectory else None)}


def bench_request(problem: PlanningProblem, repeats: int) -> dict:
    """Collision on and off for one request: build runs apart, then alternating timed plans."""
    variants = {"on": problem, "off": _off(problem)}
    builds = {k: plan(p) for k, p in variants.items()}
    timed: dict[str, list[PlanResult]] = {"on": [], "off": []}
    for _ in range(repeats):
        for k, p in variants.items():
            timed[k].append(plan(p))
    row = {k: _summary(v) for k, v in timed.items()}
    for k in variants:
        row[k]["build_time_s"] = round(builds[k].build_time_s, 4)
    off_s = row["off"]["plan_time_median_s"]
    row["ratio_on_off"] = round(row["on"]["plan_time_median_s"] / off_s, 3) if off_s else None
    return row


def _set_summary(rows: dict[str, dict]) -> dict:
    both = {k: r for k, r in rows.items() if r["on"]["success_rate"] and r["off"]["success_rate"]}
    on = sum(r["on"]["plan_time_median_s"] for r in both.values())
    off = sum(r["off"]["plan_time_median_s"] for r in both.values())
    ratios = [r["ratio_on_off"] for r in both.values()]
    return {"requests": len(rows), "solved_both_ways": len(both),
            "sum_on_s": round(on, 3), "sum_off_s": round(off, 3),
            "ratio_of_sums": round(on / off, 3) if off else None,
            "median_ratio": round(statistics.median(ratios), 3) if ratios else None,
            "max_ratio": max(ratios) if ratios else None,
            "within_goal": bool(off and on / off <= GOAL_RATIO)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("bench/results/collision.json"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--tasks", type=int, default=10)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    groups = {"seed_paths": seed_requests(), "low_and_obstacle_tasks": task_requests(args.tasks)}
    result: dict = {"benchmark": "collision on vs off",
                    "command": " ".join(["python", "-m", "bench.collision"]
                                        + (argv if argv is not None else sys.argv[1:])),
                    "machine": {"platform": platform.platform(),
                                "python": platform.python_version(), "cpus": os.cpu_count()},
                    "repeats": args.repeats, "goal_ratio": GOAL_RATIO,
                    "git": git_state(),
                    "compile": os.environ.get("MMPLAN_COMPILE", "background")}
    for group, requests in groups.items():
        rows = {}
        for name, problem in requests.items():
            rows[name] = bench_request(problem, args.repeats)
            r = rows[name]
            print(f"{name:<26} on {r['on']['plan_time_median_s'] * 1e3:7.0f} ms "
                  f"({r['on']['iterations']} it, {r['on']['status']})  off "
                  f"{r['off']['plan_time_median_s'] * 1e3:7.0f} ms ({r['off']['iterations']} it, "
                  f"{r['off']['status']})  ratio {r['ratio_on_off']}", file=sys.stderr, flush=True)
        result[group] = {"requests": rows, "summary": _set_summary(rows)}
        print(f"{group}: {json.dumps(result[group]['summary'])}", file=sys.stderr)
    result["wall_time_s"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
