"""Robustness benchmark: plan seeded random cases, re-check every returned plan, write JSON.

    python -m bench.robustness --cases 200 --out bench/results/robustness.json
    python -m bench.robustness --quick            # 19 small cases, a couple of minutes
    python -m bench.robustness --only 017,045     # re-run some cases of the suite

Cases come from ``evaluation.generate.generate_cases(n, seed)`` (reachable ones in exact tracking
mode with the default tolerances, plus ~5 % that are truly unreachable). Each case is planned
with ``solver.plan``; a returned plan (``success``) is re-checked independently with
``evaluation.recheck.plan_violations``. A reachable case counts as solved when the plan succeeds
and passes the re-check; an unreachable case counts as correct when it comes back as
``Status.UNREACHABLE`` naming exactly its offending time stamps. Every failure must carry a
reason (a message and at least one diagnostic).

Collision avoidance is on (the default) and each case's ``environment`` (tables, pillars, balls,
boxes of the scene kinds) goes into its problem. Every returned plan is also checked for
clearance by ``evaluation.clearance.check_plan`` (coal on the URDF's collision shapes, 1 kHz and
at every sample, no code shared with the planner) on the service's JSON of the plan: the
request's ``clearance_m`` from the robot's body, the floor and the obstacles, the request's
``tool_clearance_m`` for the tool, 0 between arm links. A reachable case counts as solved only
when that check passes too. Rows are appended to ``<out>.jsonl`` as they
finish, so a long run can be watched and a crash loses nothing.

What the robot executes (issue 12; ``--replay``, default ``physics``): the service's answer of
every returned plan replayed by ``evaluation.controller`` (its JointTrajectory points through
the trajectory controller's interpolation at 1 kHz, the base driven by the answer's 50 Hz
command stream through the MiR driver's ramps, 2.0 m/s^2 and 2.5 rad/s^2) and
``evaluation.physics`` (MuJoCo: servos with feed-forward, joint torques against the UR5e's
ratings), each against the request's interpolant; none of it shares code with the planner.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
import traceback
from collections import Counter
from enum import Enum
from pathlib import Path

import numpy as np

from app.convert import result_to_body
from evaluation.clearance import check_plan
from evaluation.controller import TrackingErrors, motion_from_answer, replay_controllers
from evaluation.generate import ROBOT, SCENE_KINDS, Case, generate_case, generate_cases
from evaluation.recheck import plan_violations
from evaluation.report import sampled_reference
from solver import PlanningProblem, PlanResult, Status, plan
from solver.solve import HELD_ADOPTED, HELD_FAILED, HELD_REFUSED, HELD_SKIPPED
from solver.tuning import TUNING

BUCKETS = ((50, 100), (101, 300), (301, 1000), (1001, 3000))


class Replay(str, Enum):
    """How a returned plan's execution is measured (:func:`executed`)."""

    NONE = "none"
    CONTROLLER = "controller"  # the controllers' replay
    PHYSICS = "physics"  # and MuJoCo's


def _bucket(n: int) -> str:
    for lo, hi in BUCKETS:
        if lo <= n <= hi:
            return f"{lo}-{hi}"
    return f"<{BUCKETS[0][0]}" if n < BUCKETS[0][0] else f">{BUCKETS[-1][1]}"


def run_case(case: Case, max_solve_time_s: float = 60.0, replay: Replay = Replay.NONE
             ) -> dict:
    """Plan one case and re-check the plan; a dict row for the report (never raises);
    ``replay`` says how a returned plan's execution is measured."""
    row: dict = case.summary()
    row["bucket"] = _bucket(case.n_samples)
    t0 = time.perf_counter()
    try:
        request = case.problem(max_solve_time_s=max_solve_time_s)
        r = plan(request)
        # The plan's own samples (the case's, with any it inserted between them): the
        # checks and replays pair the plan with them; the re-check takes the case's own and
        # checks the plan's against it.
        problem = r.problem if r.problem is not None else request
    except Exception as exc:  # a crash is a finding, not the end of the run
        row.update(success=False, solved=False, status="exception", iterations=0,
                   solve_time_s=time.perf_counter() - t0, build_time_s=0.0,
                   message=f"{type(exc).__name__}: {exc}", diagnostics=[],
                   traceback=traceback.format_exc(limit=8), recheck=None,
                   failure_reason="exception")
        return row
    row.update(
        success=bool(r.success), status=r.status.value, ipopt_status=r.ipopt_status,
        iterations=int(r.iterations), solve_time_s=round(float(r.solve_time_s), 4),
        build_time_s=round(float(r.build_time_s), 4),
        guess_time_s=round(float(r.guess_time_s), 4), message=r.message,
        diagnostics=[d.as_dict() for d in r.diagnostics])
    if r.has_trajectory:
        row["max_position_error_m"] = float(r.metrics.position_error_norm_max_m)
        row["max_orientation_error_deg"] = float(r.metrics.orientation_error_max_deg)
        row["base_path_length_m"] = float(r.metrics.base_path_length_m)
        row["base_rotation_rad"] = float(r.metrics.base_rotation_rad)
        row["inserted_samples"] = int((problem.inserted_mask & problem.tracked_mask).sum())
        row["knot_samples"] = int(problem.knot_mask.sum())
        row.update(_fidelity(problem, r))
    violations: list[str] | None = None
    if r.success:
        try:
            violations = plan_violations(request, r)
        except Exception as exc:
            violations = [f"re-check raised {type(exc).__name__}: {exc}"]
    row["recheck"] = violations
    row["recheck_passed"] = None if violations is None else not violations
    if r.has_trajectory:
        row["planner_clearance"] = {"min_m": r.metrics.clearance_min_m,
                                    "pair": r.metrics.clearance_pair,
                                    "t_s": r.metrics.clearance_t_s}
    row["clearance"] = exact_clearance(case, problem, r) if r.success else None
    if r.success and replay is not Replay.NONE:
        row["executed"] = executed(problem, r, physics=replay is Replay.PHYSICS)
    row["clearance_passed"] = None if row["clearance"] is None else row["clearance"]["passed"]
    if case.expect == "reachable":
        row["solved"] = bool(r.success and not violations and row["clearance_passed"])
        if r.success and violations:
            row["failure_reason"] = "recheck: " + "; ".join(violations)
        elif r.success and not row["clearance_passed"]:
            row["failure_reason"] = "clearance: " + row["clearance"]["summary"]
        elif not r.success:
            kinds = sorted({d.kind for d in r.diagnostics})
            row["failure_reason"] = r.status.value + (f" ({', '.join(kinds)})" if kinds else "")
    else:
        diag = next((d for d in r.diagnostics if d.kind == "unreachable"), None)
        expected = case.unreachable_t_s[:50]
        stamps_ok = diag is not None and len(diag.t_s) == len(expected) and bool(
            np.allclose(diag.t_s, expected, atol=1e-9))
        row["unreachable_reported"] = r.status is Status.UNREACHABLE
        row["unreachable_stamps_match"] = stamps_ok
        row["solved"] = bool(r.status is Status.UNREACHABLE and stamps_ok)
        if not row["solved"]:
            row["failure_reason"] = (f"expected unreachable, got {r.status.value}"
                                     + ("" if stamps_ok else " (time stamps differ)"))
    return row


def exact_clearance(case: Case, problem: PlanningProblem, result: PlanResult,
                    max_violations: int = 5) -> dict:
    """The exact clearance check of a returned plan (see the module doc), as a JSON row part:
    smallest distance with pair and time, per kind, the worst violations and whether it passed
    (a check that raises counts as not passed and says why)."""
    env = case.environment or {"floor": problem.environment.floor, "obstacles": []}
    col = problem.collision
    try:
        body = result_to_body(result, problem)[1]
        res = check_plan(body, ROBOT, env, self_collision=col.self_collision,
                         clearance_m=col.clearance_m, self_clearance_m=0.0,
                         tool_clearance_m=col.tool_clearance_m)
    except Exception as exc:  # a crash of the check is a finding too
        return {"passed": False, "summary": f"check raised {type(exc).__name__}: {exc}"}
    worst = [{"a": v.a, "b": v.b, "kind": v.kind, "threshold_m": v.threshold_m,
              "min_distance_m": round(v.min_distance_m, 5), "t_min_s": round(v.t_min_s, 4),
              "t_start_s": round(v.t_start_s, 4), "t_end_s": round(v.t_end_s, 4)}
             for v in res.violations[:max_violations]]
    summary = "; ".join(f"{v['a']} / {v['b']} {v['min_distance_m'] * 1e3:.1f} mm < "
                        f"{v['threshold_m'] * 1e3:.0f} mm at t = {v['t_min_s']:.3f} s"
                        for v in worst[:2])
    return {"passed": res.ok, "min_clearance_m": round(res.min_clearance_m, 5),
            "pair": list(res.pair), "t_s": round(res.t_s, 4), "n_times": res.n_times,
            "elapsed_s": round(res.elapsed_s, 3),
            "by_kind": {k: {"distance_m": round(d, 5), "pair": list(pair), "t_s": round(t, 4)}
                        for k, (d, pair, t) in res.by_kind().items()},
            "violations": len(res.violations), "worst_violations": worst, "summary": summary}


def executed(problem: PlanningProblem, result: PlanResult, physics: bool) -> dict:
    """What the robot executes of a returned plan (module doc), as a JSON row part: the tool's
    largest position (m) and orientation (deg) errors against the request's interpolant over
    the 1 kHz grid (which holds the samples), with the base's ramp lag (m) and, with
    ``physics``, the same in MuJoCo with the largest joint torque over its rating. A replay
    that raises says so."""
    try:
        motion = motion_from_answer(result_to_body(result, problem)[1])
        ref = sampled_reference(problem)
        ctrl = replay_controllers(motion, ref)
        out = {"base_commands_source": ctrl.base_commands_source,
               **_worst(ctrl.tracking_controller_ramped_base),
               "base_lag_ramped_max_m": ctrl.base_lag_ramped_max_m,
               "acceleration_sign_flip_run_max": ctrl.acceleration_sign_flip_run_max,
               "last_point_at_rest": ctrl.last_point_at_rest}
        if physics:
            from evaluation.physics import replay_physics  # MuJoCo only when asked for

            ph = replay_physics(motion, ref)
            out["physics"] = {**_worst(ph.tracking), "tool_vs_plan_max_m": ph.tool_vs_plan_max_m,
                              "torque_to_rating_max": ph.torque_to_rating_max,
                              "torque_max_nm": ph.torque_max_nm}
    except Exception as exc:  # a crash of a replay is a finding too
        return {"error": f"{type(exc).__name__}: {exc}"}
    return out


def _worst(e: TrackingErrors) -> dict:
    """The largest position (m) and orientation (deg) errors over the dense grid (which holds
    the samples), and when the position's occurs (s)."""
    return {"position_error_max_m": e.position_error_between_max_m,
            "t_position_error_max_s": e.t_position_error_between_max_s,
            "orientation_error_max_deg": e.orientation_error_between_max_deg}


def has_reason(row: dict) -> bool:
    """A failure carries a reason: a message and a diagnostic (budget stops: a message naming
    the budget, since a stop whose last iterate passes every check has no diagnostic)."""
    if row.get("success"):
        return True
    msg = row.get("message") or ""
    return bool(msg.strip() and (row.get("diagnostics") or "budget" in msg))


def _start_class(row: dict) -> str:
    """none, facing (a fixed start heading any way) or across (45-180 deg off the path)."""
    if not row.get("fixed_start"):
        return "none"
    return "across" if (row.get("params") or {}).get("fixed_start_across") else "facing"


def _fidelity(problem: PlanningProblem, r: PlanResult) -> dict:
    """Between samples and near singularities: the plan's dense maxima against its own
    tolerances, its singularity margins, and whether its diagnostics say so where it falls
    short (the advisories of issue 12)."""
    m, tr = r.metrics, problem.tracking
    kinds = {d.kind for d in r.diagnostics}
    return {
        "between": {
            "position_error_max_m": m.position_error_between_max_m,
            "orientation_error_max_deg": m.orientation_error_between_max_deg,
            "position_tolerance_m": tr.position_tolerance_m,
            "orientation_tolerance_deg": tr.orientation_tolerance_deg,
            "advised": "beyond_tolerance_between_samples" in kinds},
        "singularity": {
            "wrist_margin_min": m.wrist_singularity_margin_min,
            "elbow_margin_min": m.elbow_singularity_margin_min,
            "manipulability_min": m.manipulability_min,
            "wrist_advised": "near_wrist_singularity" in kinds,
            "elbow_advised": "near_elbow_singularity" in kinds},
    }


def _within_between(row: dict, factor: float) -> bool | None:
    """Whether a plan's dense tracking errors stay within ``factor`` times its tolerances."""
    b = row.get("between")
    if not b or b["position_error_max_m"] is None:
        return None
    return bool(b["position_error_max_m"] <= factor * b["position_tolerance_m"]
                and b["orientation_error_max_deg"] <= factor * b["orientation_tolerance_deg"])


# What tracking.between_samples 'auto' did, read from a plan's message (solver.solve's notes).
_SECOND_PLAN = (("adopted", HELD_ADOPTED), ("refused_singularity", HELD_REFUSED),
                ("failed", HELD_FAILED), ("skipped", HELD_SKIPPED))


def _second_plan(row: dict) -> str:
    """adopted, refused_singularity, failed or none: auto's second plan, held between samples."""
    msg = row.get("message") or ""
    return next((name for name, text in _SECOND_PLAN if text in msg), "none")


def summarise_fidelity(rows: list[dict], margin: float = 0.15) -> dict:
    """Issue 12's figures over the returned plans (solved or not by the re-checks, which
    fail a plan under ``margin`` that does not say so): between-sample errors within 2x the
    tolerance (and whether those beyond say so), singularity margins at ``margin`` (and
    whether those under it say so)."""
    solved = [r for r in rows if r.get("success") and r.get("between")]
    dense = [r for r in solved if _within_between(r, 2.0) is not None]
    beyond = [r for r in dense if not _within_between(r, 2.0)]
    ratios = sorted(r["between"]["position_error_max_m"] / r["between"]["position_tolerance_m"]
                    for r in dense)
    wrist_low = [r for r in solved if r["singularity"]["wrist_margin_min"] < margin]
    elbow_low = [r for r in solved if r["singularity"]["elbow_margin_min"] < margin]
    return {
        "plans": len(solved),
        "between_evaluated": len(dense),
        "between_within_2x_tolerance": len(dense) - len(beyond),
        "between_beyond_2x_advised": sum(r["between"]["advised"] for r in beyond),
        "between_beyond_2x_cases": [r["case_id"] for r in beyond],
        "between_beyond_2x_corners_named": sum(
            any(d.get("kind") == "reference_corner" for d in r.get("diagnostics") or [])
            for r in beyond),
        "between_second_plan": {name: [r["case_id"] for r in solved if _second_plan(r) == name]
                                for name, _ in _SECOND_PLAN},
        "between_plans_with_inserted_samples": sum(bool(r.get("inserted_samples"))
                                                   for r in solved),
        "between_inserted_samples_total": sum(r.get("inserted_samples") or 0 for r in solved),
        "between_position_error_over_tolerance_median": (
            round(statistics.median(ratios), 3) if ratios else None),
        "between_position_error_over_tolerance_max": round(ratios[-1], 3) if ratios else None,
        **summarise_executed(solved),
        "singularity_margin": margin,
        "wrist_margin_at_least": len(solved) - len(wrist_low),
        "wrist_below_advised": sum(r["singularity"]["wrist_advised"] for r in wrist_low),
        "elbow_margin_at_least": len(solved) - len(elbow_low),
        "elbow_below_advised": sum(r["singularity"]["elbow_advised"] for r in elbow_low),
    }


def summarise_executed(plans: list[dict]) -> dict:
    """Over the returned plans replayed (:func:`executed`): how many the robot executes within
    twice their tolerances (position and orientation), the ratio of its largest position error
    to the tolerance (median, 90th percentile, max), and in MuJoCo the same with the largest
    joint torque over its rating."""
    out: dict = {}
    for name, part in (("executed", lambda r: r["executed"]),
                       ("physics", lambda r: r["executed"].get("physics"))):
        done = [(r, part(r)) for r in plans if r.get("executed") and "error" not in r["executed"]
                and part(r)]
        ratio = [e["position_error_max_m"] / r["between"]["position_tolerance_m"]
                 for r, e in done]
        beyond = [r["case_id"] for (r, e), x in zip(done, ratio, strict=True)
                  if x > 2.0 or e["orientation_error_max_deg"]
                  > 2.0 * r["between"]["orientation_tolerance_deg"]]
        q = np.quantile(ratio, [0.5, 0.9, 1.0]).round(3).tolist() if done else None
        out[f"{name}_evaluated"] = len(done)
        out[f"{name}_within_2x_tolerance"] = len(done) - len(beyond)
        out[f"{name}_beyond_2x_cases"] = beyond
        out[f"{name}_position_error_over_tolerance_median_p90_max"] = q
    runs = [(r["executed"]["acceleration_sign_flip_run_max"], r["case_id"]) for r in plans
            if "acceleration_sign_flip_run_max" in (r.get("executed") or {})]
    # Chatter (tracking.knots): the replayed accelerations' longest run of sign flips.
    out["acceleration_sign_flip_run_max"] = max(runs)[0] if runs else None
    out["acceleration_chatter_cases"] = sorted(c for x, c in runs
                                               if x >= TUNING.knots_min_flip_run)
    out["knots_plans"] = [r["case_id"] for r in plans if r.get("knot_samples")]
    out["knots_total"] = sum(r.get("knot_samples") or 0 for r in plans)
    replay_errors = [r["case_id"] for r in plans if "error" in (r.get("executed") or {})]
    torques = [(r["executed"]["physics"]["torque_to_rating_max"], r["case_id"]) for r in plans
               if (r.get("executed") or {}).get("physics")]
    out["replay_errors"] = replay_errors
    out["physics_torque_to_rating_max"] = (
        {"ratio": round(max(torques)[0], 3), "case_id": max(torques)[1]} if torques else None)
    out["physics_over_rating_cases"] = [c for t, c in torques if t > 1.0]
    return out


def summarise(rows: list[dict]) -> dict:
    reach = [r for r in rows if r["expect"] == "reachable"]
    bad = [r for r in rows if r["expect"] == "unreachable"]
    returned = [r for r in rows if r.get("success")]
    passed = [r for r in returned if r.get("recheck_passed")]
    failures = [r for r in rows if not r.get("solved")]
    by_bucket: dict[str, dict] = {}
    for lo, hi in BUCKETS:
        key = f"{lo}-{hi}"
        sel = [r for r in reach if r["bucket"] == key and r["status"] != "exception"]
        times = [r["solve_time_s"] for r in sel]
        ok_times = [r["solve_time_s"] for r in sel if r["solved"]]
        by_bucket[key] = {
            "cases": len(sel),
            "solved": sum(r["solved"] for r in sel),
            "median_solve_time_s": round(statistics.median(times), 3) if times else None,
            "median_solve_time_solved_s": (round(statistics.median(ok_times), 3)
                                           if ok_times else None),
            "max_solve_time_s": round(max(times), 3) if times else None,
            "median_iterations": (statistics.median([r["iterations"] for r in sel])
                                  if sel else None),
            "median_build_time_s": (round(statistics.median([r["build_time_s"] for r in sel]), 3)
                                    if sel else None),
        }
    by_kind: dict[str, dict] = {}
    for r in reach:
        k = by_kind.setdefault(r["kind"], {"cases": 0, "solved": 0})
        k["cases"] += 1
        k["solved"] += int(r["solved"])
    checked = [r for r in returned if r.get("clearance") is not None]
    clear = [r for r in checked if r["clearance_passed"]]
    scene = [r for r in reach if r.get("environment") is not None]
    by_mode: dict[str, dict] = {}
    for r in reach:
        k = by_mode.setdefault(r["orientation"], {"cases": 0, "solved": 0})
        k["cases"] += 1
        k["solved"] += int(r["solved"])
    by_start: dict[str, dict] = {}
    for r in reach:
        k = by_start.setdefault(_start_class(r), {"cases": 0, "solved": 0})
        k["cases"] += 1
        k["solved"] += int(r["solved"])
    return {
        "cases": len(rows),
        "reachable_cases": len(reach),
        "reachable_solved": sum(r["solved"] for r in reach),
        "success_rate_exact": round(sum(r["solved"] for r in reach) / len(reach), 4)
        if reach else None,
        "returned_plans": len(returned),
        "recheck_passed": len(passed),
        "recheck_pass_rate": round(len(passed) / len(returned), 4) if returned else None,
        "clearance_checked": len(checked),
        "clearance_passed": len(clear),
        "clearance_pass_rate": round(len(clear) / len(checked), 4) if checked else None,
        "clearance_min_m": (min(r["clearance"]["min_clearance_m"] for r in checked
                                if "min_clearance_m" in r["clearance"]) if checked else None),
        "clearance_min_by_kind_m": _min_by_clearance_kind(checked),
        "scene_cases": len(scene),
        "scene_solved": sum(r["solved"] for r in scene),
        "plain_cases": len(reach) - len(scene),
        "plain_solved": sum(r["solved"] for r in reach if r.get("environment") is None),
        "unreachable_cases": len(bad),
        "unreachable_reported_with_stamps": sum(r["solved"] for r in bad),
        "failures_with_reason": sum(has_reason(r) for r in failures),
        "failures_with_a_diagnostic": sum(bool(r.get("diagnostics")) for r in failures),
        "failures": len(failures),
        "failure_statuses": dict(Counter(r["status"] for r in failures)),
        "failure_diagnostic_kinds": dict(Counter(d["kind"] for r in failures
                                                 for d in r.get("diagnostics") or [])),
        "failure_reasons": dict(Counter(r.get("failure_reason", "?") for r in failures)),
        "failed_cases": [r["case_id"] for r in failures],
        "by_sample_bucket": by_bucket,
        "by_kind": by_kind,
        "by_orientation_mode": by_mode,
        "by_fixed_start": by_start,
        "total_solve_time_s": round(sum(r["solve_time_s"] for r in rows), 1),
        "fidelity": summarise_fidelity(rows),
    }


def _min_by_clearance_kind(rows: list[dict]) -> dict[str, dict]:
    """Per clearance kind (self, body, floor, obstacle): the smallest exact distance over the
    rows, with its case, pair and time."""
    out: dict[str, dict] = {}
    for r in rows:
        for kind, v in (r["clearance"].get("by_kind") or {}).items():
            if kind not in out or v["distance_m"] < out[kind]["distance_m"]:
                out[kind] = dict(v, case_id=r["case_id"])
    return out


def git_state() -> dict:
    """The commit the run used and whether the planner's files differed from it."""
    import subprocess

    def git(*a: str) -> str:
        try:
            return subprocess.run(["git", *a], capture_output=True, text=True, timeout=10,
                                  cwd=Path(__file__).resolve().parents[1]).stdout
        except (OSError, subprocess.SubprocessError):
            return ""

    # Porcelain lines are "XY path": not stripped, or the first line's " M" loses its space.
    dirty = git("status", "--porcelain", "--", "solver", "robots")
    return {"commit": git("rev-parse", "HEAD").strip(),
            "uncommitted_planner_files": [ln[3:] for ln in dirty.splitlines() if ln.strip()]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="bench/results/robustness.json")
    ap.add_argument("--quick", action="store_true",
                    help="19 small cases (<= 150 samples, <= 20 s; 7 scene cases), a smoke run")
    ap.add_argument("--only", default="", help="comma-separated case ids or index prefixes")
    ap.add_argument("--max-solve-time", type=float, default=60.0)
    ap.add_argument("--shard", default="", help="k/m: run only cases with index % m == k")
    ap.add_argument("--summarise", nargs="*", default=None, metavar="JSONL",
                    help="only summarise finished rows from these .jsonl files (partial or "
                    "sharded runs) into --out")
    ap.add_argument("--replay", type=Replay, choices=list(Replay), default=Replay.PHYSICS,
                    help="measure what the robot executes of each returned plan: the "
                    "controllers' replay, and MuJoCo's (default), or none")
    ap.add_argument("--save-failures", default="",
                    help="directory to save failing cases as JSON (e.g. bench/cases)")
    args = ap.parse_args(argv)

    if args.summarise is not None:
        rows = [json.loads(ln) for f in args.summarise for ln in Path(f).read_text().splitlines()
                if ln.strip()]
        rows = list({r["case_id"]: r for r in rows}.values())
        rows.sort(key=lambda r: r["case_id"])
        report = {"benchmark": "robustness", "summarised_from": args.summarise,
                  "summary": summarise(rows), "cases": rows}
        Path(args.out).write_text(json.dumps(report, indent=1))
        print(json.dumps(report["summary"], indent=1))
        return 0
    if args.quick:
        kinds = ("wall_ellipse", "floor_polygon", "wall_raster", "floor_spline", "helix",
                 "floor_fourier", "wall_polygon", "floor_raster", "wall_spline",
                 "floor_ellipse")
        cases = [generate_case(args.seed * 1_000_003 + i, kind=k,
                               n_samples=int(np.random.default_rng(i).integers(50, 151)),
                               duration_s=float(np.random.default_rng(i + 99).uniform(8, 20)),
                               orientation=("full", "tool_axis", "free")[i % 3],
                               case_id=f"q{i:02d}-{k}") for i, k in enumerate(kinds)]
        cases += [generate_case(args.seed + 500 + i, kind=k, n_samples=80, case_id=f"q{10+i}-{k}")
                  for i, k in enumerate(("unreachable_above", "unreachable_below"))]
        cases += [generate_case(args.seed * 1_000_003 + 20 + i, kind=k,
                                n_samples=int(np.random.default_rng(i + 20).integers(50, 151)),
                                duration_s=float(np.random.default_rng(i + 119).uniform(8, 20)),
                                case_id=f"q{12 + i:02d}-{k}")
                  for i, k in enumerate(SCENE_KINDS)]
    else:
        cases = generate_cases(args.cases, seed=args.seed)
    if args.only:
        want = [w.strip() for w in args.only.split(",") if w.strip()]
        cases = [c for c in cases if any(c.case_id.startswith(w) for w in want)]
    if args.shard:
        k, m = (int(x) for x in args.shard.split("/"))
        cases = [c for i, c in enumerate(cases) if i % m == k]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    progress = out.with_suffix(".jsonl")
    progress.write_text("")
    rows = []
    git_at_start = git_state()
    t_run = time.perf_counter()
    for i, case in enumerate(cases):
        row = run_case(case, args.max_solve_time, args.replay)
        rows.append(row)
        with progress.open("a") as f:
            f.write(json.dumps(row) + "\n")
        flag = "ok " if row["solved"] else "BAD"
        print(f"[{i + 1:3d}/{len(cases)}] {flag} {row['case_id']:<28} n={row['n_samples']:<5} "
              f"{row['orientation']:<9} {row['status']:<18} it={row['iterations']:<5} "
              f"{row['solve_time_s']:7.2f} s" + ("" if row["solved"] else
                                                 f"  {row.get('failure_reason')}"),
              flush=True)
        if args.save_failures and not row["solved"]:
            d = Path(args.save_failures)
            d.mkdir(parents=True, exist_ok=True)
            case.save(d / f"{case.case_id}.json")
    report = {
        "benchmark": "robustness",
        "command": " ".join([Path(sys.executable).name, "-m", "bench.robustness"]
                            + (argv if argv is not None else sys.argv[1:])),
        "seed": args.seed,
        "quick": args.quick,
        "max_solve_time_s": args.max_solve_time,
        "tracking": "exact, position tolerance 1 mm, orientation tolerance 0.5 deg",
        "collision": "on (the default: body, self, floor, the case's obstacles), clearance "
                     "re-checked exactly (evaluation.clearance, 1 kHz)",
        "git": git_at_start,
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "cpus": os.cpu_count()},
        "wall_time_s": round(time.perf_counter() - t_run, 1),
        "summary": summarise(rows),
        "cases": rows,
    }
    out.write_text(json.dumps(report, indent=1))
    s = report["summary"]
    print(json.dumps({k: s[k] for k in ("success_rate_exact", "recheck_pass_rate",
                                        "clearance_pass_rate", "scene_solved", "scene_cases",
                                        "unreachable_reported_with_stamps", "unreachable_cases",
                                        "failure_reasons")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
