"""Long jobs: a ten-minute printing pass planned as ``mmplan plan`` plans it, per sample count.

    python -m bench.long_jobs --out bench/results/long_jobs.json [--sizes 1200 12000 20000]
                              [--collision on off] [--ipopt '{"ipopt.mumps_pivot_order": 7}']

The job: a horizontal circle of radius 1.5 m at 0.8 m height (world frame), tool pointing
down, 600 s, cyclic, every other request field at its default (collision avoidance on). Each
(sample count, collision) case runs in a fresh interpreter, so its peak RSS (``VmHWM``) and
its NLP builds are its own, and goes the way of ``mmplan plan REQUEST.json``: the request is
validated, turned into the core's problem and planned by :func:`app.convert.plan_job` (which
also writes the answer's JSON with its ROS messages), within the service's default budget.

Besides the totals, the child times the planner's phases by wrapping the functions
:mod:`solver.solve` calls (NLP builds, initial guesses, Ipopt, the result of each solve with its
metrics and clearance, the returned plan's dense metrics) and notes how much each phase raised
the peak RSS; Ipopt's own statistics split its time into function evaluations and the rest.
Phases nest (a result's clearance report is inside the result): the JSON keeps them apart.
``--ipopt`` merges options into the planner's Ipopt options in every child as
``bench.ipopt_options`` does (a null value removes one, ``warm:`` keys go to warm starts only),
to compare an option set against the defaults on the same job; the refinement's own options
(``START_OPTIONS``, its barrier) still win.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DURATION_S = 600.0
RADIUS_M = 1.5
HEIGHT_M = 0.8
WARM_UP_SAMPLES = 200  # the same NLP modes over 60 s: compiles the stage functions quickly
WARM_UP_DURATION_S = 60.0
_EVAL_STATS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")


def _status_kib() -> dict[str, int]:
    """VmRSS and VmHWM of this process (KiB), from /proc/self/status."""
    out = {}
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(("VmRSS:", "VmHWM:")):
                key, value = line.split(":", 1)
                out[key] = int(value.split()[0])
    return out


def circle_request(n_samples: int, collision: bool, duration_s: float = DURATION_S
                   ) -> dict[str, Any]:
    """The long job as a /plan request body (world frame, SI units)."""
    import numpy as np

    from solver.trajectories import horizontal_circle

    t, p, o = horizontal_circle(center_m=(0.0, 0.0, HEIGHT_M), radius_m=RADIUS_M,
                                duration_s=duration_s, n_samples=n_samples)
    body: dict[str, Any] = {"robot": "ur5e_mir100",
                            "trajectory": {"times": np.round(t, 9).tolist(),
                                           "positions": np.round(p, 9).tolist(),
                                           "orientations": o.tolist()},
                            "orientation": "full", "cyclic": True}
    if not collision:
        body["collision"] = {"enabled": False}
    return body


class _Phases:
    """Wall time, calls and peak-RSS growth per wrapped function (see the module docstring)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)
        self.hwm_growth_kib: dict[str, int] = defaultdict(int)
        self.last_s: dict[str, float] = {}
        self.ipopt: list[dict[str, Any]] = []

    def wrap(self, owner: Any, attr: str, name: str,
             after: Callable[[tuple, Any], None] | None = None) -> None:
        inner = getattr(owner, attr)

        def timed(*args: Any, **kwargs: Any) -> Any:
            hwm0 = _status_kib()["VmHWM"]
            t0 = time.perf_counter()
            try:
                out = inner(*args, **kwargs)
            finally:
                self.last_s[name] = time.perf_counter() - t0
                self.seconds[name] += self.last_s[name]
                self.calls[name] += 1
                self.hwm_growth_kib[name] += _status_kib()["VmHWM"] - hwm0
            if after is not None:
                after(args, out)
            return out

        setattr(owner, attr, timed)

    def ipopt_stats(self, args: tuple, _out: Any) -> None:
        """After a ``Planner._solve``: Ipopt's own figures for that solve."""
        built = args[2]
        stats = built.tr.solver.stats()
        solve_s = self.last_s["solve_incl_result"]
        result_s = self.last_s.get("result_per_solve", 0.0)
        row = {"samples": built.tr.key.n_intervals + 1, "build_time_s": built.build_time_s,
               "iterations": int(stats.get("iter_count", 0)),
               "return_status": str(stats.get("return_status", "")),
               "solve_s": solve_s, "result_s": result_s, "ipopt_s": solve_s - result_s,
               "t_wall_callback_s": float(stats.get("t_wall_callback_fun", 0.0))}
        evals = 0.0
        for key in _EVAL_STATS:
            t = float(stats.get(f"t_wall_{key}", 0.0))
            row[f"t_wall_{key}_s"] = t
            row[f"n_call_{key}"] = int(stats.get(f"n_call_{key}", 0))
            evals += t
        row["t_wall_function_evaluations_s"] = evals
        self.ipopt.append(row)


def _install(phases: _Phases) -> None:
    """Wrap what the planner calls, by the names :mod:`solver.solve` and
    :mod:`app.convert` look them up under."""
    import app.convert as convert
    import solver.solve as solve

    phases.wrap(solve, "initial_guess", "guess")
    phases.wrap(solve, "from_coarse_plan", "guess_from_coarse_plan")
    phases.wrap(solve, "_result", "result_per_solve")
    phases.wrap(solve, "clearance_report", "clearance_report")
    phases.wrap(solve, "check_plan", "check_plan")
    phases.wrap(solve, "compute_metrics", "compute_metrics")
    phases.wrap(solve, "ee_poses_world", "ee_poses_world")
    phases.wrap(solve, "_with_dense_metrics", "dense_metrics")
    phases.wrap(solve, "worst_shortfall_m", "guess_clearance_check")
    phases.wrap(solve.Planner, "_solve", "solve_incl_result", after=phases.ipopt_stats)
    phases.wrap(convert, "result_to_body", "answer_body")
    phases.wrap(convert, "dumps", "answer_json")


def child(n_samples: int, collision: bool, duration_s: float = DURATION_S,
          ipopt: dict[str, Any] | None = None) -> dict[str, Any]:
    """Plan one case in this process (with ``ipopt`` merged into the Ipopt options);
    everything measured, as a dict."""
    t_start = time.perf_counter()
    from app.convert import plan_job, request_to_problem, ros_options
    from app.schemas import PlanRequest
    from app.settings import Settings

    if ipopt:  # bench.ipopt_options' merge (its imports only when asked for)
        from bench.ipopt_options import use_options

        use_options(ipopt)

    t_imported = time.perf_counter()
    phases = _Phases()
    _install(phases)
    raw = circle_request(n_samples, collision, duration_s)
    settings = Settings()
    t0 = time.perf_counter()
    req = PlanRequest.model_validate(raw)
    problem = request_to_problem(req, max_samples=settings.max_samples,
                                 max_solve_time_s=settings.max_solve_time_s)
    t_problem = time.perf_counter()
    last: dict[str, float] = {}

    def progress(k: int, violation: float, seconds_left: float = 0.0) -> None:
        last.update(iteration=k, violation=violation, seconds_left=seconds_left)

    outcome = plan_job(problem, note="", ros=ros_options(req), progress=progress)
    t_planned = time.perf_counter()
    body = json.loads(outcome.body)  # as the CLI does before it writes the file
    t_end = time.perf_counter()
    mem = _status_kib()
    solver = body.get("solver", {})
    return {
        "samples": n_samples, "collision": collision, "status": outcome.status,
        "http_status": outcome.http_status, "message": body.get("message", ""),
        "wall_s": t_end - t0, "import_s": t_imported - t_start,
        "request_to_problem_s": t_problem - t0, "plan_job_s": t_planned - t_problem,
        "answer_parse_s": t_end - t_planned,
        "build_time_s": outcome.build_time_s, "solve_time_s": outcome.solve_time_s,
        "iterations": outcome.iterations, "attempts": solver.get("attempts", []),
        "budget_s": float(problem.max_solve_time_s),
        "answer_bytes": len(outcome.body), "peak_rss_mib": mem["VmHWM"] / 1024,
        "final_rss_mib": mem["VmRSS"] / 1024,
        "phases_s": dict(phases.seconds), "phase_calls": dict(phases.calls),
        "phase_peak_growth_mib": {k: v / 1024 for k, v in phases.hwm_growth_kib.items()},
        "ipopt": phases.ipopt,
        "metrics": {k: body.get("metrics", {}).get(k) for k in (
            "position_error_norm_max_m", "orientation_error_max_deg", "clearance_min_m")},
        "last_progress": last,
    }


def _run_child(n_samples: int, collision: bool, duration_s: float = DURATION_S,
               ipopt: str = "{}", **env: str) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "bench.long_jobs", "--child", str(n_samples),
           "--collision", "on" if collision else "off", "--duration", str(duration_s),
           "--ipopt", ipopt]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False,
                          env={**os.environ, **env})
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"samples": n_samples, "collision": collision, "status": "crashed",
                "returncode": proc.returncode, "stderr": proc.stderr[-2000:]}
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["process_wall_s"] = wall
    return row


def _summary(row: dict[str, Any]) -> str:
    if row["status"] == "crashed":
        return f"{row['samples']:>6} collision={row['collision']}: crashed"
    ph = row["phases_s"]
    return (f"{row['samples']:>6} collision={'on ' if row['collision'] else 'off'} "
            f"{row['status']:<10} wall {row['wall_s']:6.2f} s (build {row['build_time_s']:.2f},"
            f" guess {ph.get('guess', 0):.2f}, solve+result {ph.get('solve_incl_result', 0):.2f}"
            f", dense {ph.get('dense_metrics', 0):.2f}, answer "
            f"{ph.get('answer_body', 0) + ph.get('answer_json', 0):.2f}) "
            f"{row['iterations']} it, peak {row['peak_rss_mib']:.0f} MiB, "
            f"{row['wall_s'] / row['samples'] * 1e3:.3f} ms/sample")


def _git_head() -> str:
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                         capture_output=True, text=True, check=False)
    return out.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1200, 12000, 20000])
    ap.add_argument("--collision", nargs="+", choices=["on", "off"], default=["on", "off"])
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--warm-compile", action="store_true",
                    help=f"first plan {WARM_UP_SAMPLES} samples per collision setting with "
                    "MMPLAN_COMPILE=sync, so that the timed runs find compiled stage functions")
    ap.add_argument("--commit", default=None,
                    help="what tree this is, when not a git work tree (e.g. a git archive)")
    ap.add_argument("--ipopt", default="{}",
                    help="JSON object merged into the planner's Ipopt options in every child, "
                    "as bench.ipopt_options merges them (warm: keys for warm starts; the "
                    "refinement's own ipopt.mu_init still wins)")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--duration", type=float, default=DURATION_S, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    try:
        ipopt = json.loads(args.ipopt)
    except json.JSONDecodeError as e:
        ap.error(f"--ipopt is not JSON: {e}")
    if not isinstance(ipopt, dict):
        ap.error("--ipopt must be a JSON object")
    if args.child is not None:
        print(json.dumps(child(args.child, args.collision[0] == "on", args.duration, ipopt)))
        return 0
    out: dict[str, Any] = {
        "commit": args.commit or _git_head(), "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "compile": os.environ.get("MMPLAN_COMPILE", "background (default)"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_avg_at_start": os.getloadavg()},
        "job": {"path": "horizontal circle", "radius_m": RADIUS_M, "height_m": HEIGHT_M,
                "duration_s": DURATION_S, "cyclic": True, "orientation": "full"},
        "ipopt_options": ipopt, "warm_up": [], "rows": []}
    if args.warm_compile:
        # Each mode's stage functions compiled (and cached on disk) before the timed runs.
        for collision in args.collision:
            row = _run_child(WARM_UP_SAMPLES, collision == "on", WARM_UP_DURATION_S,
                             args.ipopt, MMPLAN_COMPILE="sync")
            out["warm_up"].append({k: row.get(k) for k in ("samples", "collision", "status",
                                                             "wall_s", "build_time_s",
                                                             "stderr")})
    for collision in args.collision:
        for n in args.sizes:
            row = _run_child(n, collision == "on", ipopt=args.ipopt)
            print(_summary(row), flush=True)
            out["rows"].append(row)
            out["machine"]["load_avg_at_end"] = os.getloadavg()
            if args.out is not None:  # after every case: a long run leaves what it measured
                args.out.parent.mkdir(parents=True, exist_ok=True)
                args.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
