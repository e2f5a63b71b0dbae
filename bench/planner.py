"""Planner benchmark: plan times on the seed's trajectories and against the sample count.

    python -m bench.planner --out bench/results/planner.json [--repeats 7] [--quick]

Plan time = initial guess + Ipopt solve + result (what a request pays once the NLP of its
structure is built); the one-time build is reported apart. Warm: a re-plan of the same
structure for a target shifted by 2 cm, warm-started from the previous plan (primal and
dual). From its optimum: a cold solve (the cold plans' NLP and options) started at the cold
plan's own optimum, primal values only: the floor of any cold plan, whatever its guess. Runs
in one process, one after another, so ratios compare like with like.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from solver import PlanningProblem
from solver.result import PlanResult
from solver.solve import Planner
from solver.trajectories import SEED_TRAJECTORIES, ellipse


def _row(results: list, build_s: float) -> dict:
    times = [r.solve_time_s for r in results]
    ok = [r for r in results if r.success]
    last = results[-1]
    return {
        "success_rate": len(ok) / len(results),
        "plan_time_median_s": statistics.median(times),
        "plan_time_min_s": min(times),
        "guess_time_median_s": statistics.median(r.guess_time_s for r in results),
        "iterations": last.iterations,
        "build_time_s": build_s,
        "max_position_error_m": (last.metrics.position_error_norm_max_m
                                 if last.has_trajectory else None),
        "max_orientation_error_deg": (last.metrics.orientation_error_max_deg
                                      if last.has_trajectory else None),
        "status": last.status.value,
    }


def _from_optimum(planner: Planner, problem: PlanningProblem, plan: PlanResult,
                  repeats: int) -> list[PlanResult]:
    """Cold solves started at ``plan``'s own optimum, primal values only (no multipliers).

    The best any initial guess could do: what a cold plan costs even with a perfect guess.
    """
    assert plan.warm_start is not None
    return [planner.plan_from_point(problem, plan.warm_start.x, plan.warm_start.q_posture)
            for _ in range(repeats)]


def bench_seed(repeats: int) -> dict:
    out = {}
    for name, make in SEED_TRAJECTORIES.items():
        planner = Planner()
        t, p, o = make()
        problem = PlanningProblem(t, p, o, cyclic=True)
        first = planner.plan(problem)
        cold = [planner.plan(problem) for _ in range(repeats)]
        shifted = PlanningProblem(t, p + np.array([0.02, 0.0, 0.0]), o, cyclic=True)
        warm_first = planner.plan(shifted, warm_start=first)  # builds the warm-start NLP
        warm = [planner.plan(shifted, warm_start=first) for _ in range(repeats)]
        out[name] = {"cold": _row(cold, first.build_time_s),
                     "warm": _row(warm, warm_first.build_time_s),
                     "from_optimum": _row(_from_optimum(planner, problem, first, repeats), 0.0)}
        print(f"{name}: cold {out[name]['cold']['plan_time_median_s'] * 1e3:.0f} ms "
              f"({out[name]['cold']['iterations']} it), warm "
              f"{out[name]['warm']['plan_time_median_s'] * 1e3:.0f} ms "
              f"({out[name]['warm']['iterations']} it), from its optimum "
              f"{out[name]['from_optimum']['plan_time_median_s'] * 1e3:.0f} ms "
              f"({out[name]['from_optimum']['iterations']} it), build {first.build_time_s:.2f} s",
              file=sys.stderr)
    return out


def bench_scaling(sizes: list[int], repeats: int) -> dict:
    out = {}
    for n in sizes:
        planner = Planner()
        t, p, o = ellipse(n_samples=n)
        problem = PlanningProblem(t, p, o, cyclic=True)
        first = planner.plan(problem)
        runs = [planner.plan(problem) for _ in range(repeats)]
        row = _row(runs, first.build_time_s)
        row["time_per_iteration_s"] = row["plan_time_median_s"] / max(row["iterations"], 1)
        # iterations count every level of a coarse-to-fine plan (see solver.guess)
        row["coarse_to_fine"] = "refined from " in runs[-1].message
        out[str(n)] = row
        print(f"N={n}: {row['plan_time_median_s'] * 1e3:.0f} ms, {row['iterations']} it, "
              f"{row['time_per_iteration_s'] * 1e3:.1f} ms/it, build {first.build_time_s:.2f} s",
              file=sys.stderr)
    ns = np.array([int(k) for k in out])
    ts = np.array([out[k]["plan_time_median_s"] for k in out])
    its = np.array([out[k]["time_per_iteration_s"] for k in out])
    slope = float(np.polyfit(np.log(ns), np.log(ts), 1)[0]) if ns.size > 1 else None
    slope_it = float(np.polyfit(np.log(ns), np.log(its), 1)[0]) if ns.size > 1 else None
    return {"by_samples": out, "loglog_slope_plan_time": slope,
            "loglog_slope_time_per_iteration": slope_it}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("bench/results/planner.json"))
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="3 repeats, N up to 400")
    args = ap.parse_args(argv)
    repeats = 3 if args.quick else args.repeats
    sizes = [100, 200, 400] if args.quick else [100, 200, 400, 800, 1600]
    t0 = time.perf_counter()
    result = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count()},
        "repeats": repeats,
        "seed_trajectories_n100": bench_seed(repeats),
        "scaling_ellipse": bench_scaling(sizes, max(1, repeats // 2)),
    }
    result["wall_time_s"] = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
