"""The evaluation report: the seed's evidence (tables, weight sweep, cyclicity, plots) for mmplan
and the two baselines, measured in one run.

``python -m evaluation.report --out DIR [--quick] [--physics | --no-physics]`` (or
``mmplan report``, ``make report``) writes ``DIR/report.md``, ``DIR/report.json`` and PNG
figures. ``--quick`` skips the SLSQP baseline, the fine-grid plans and the MuJoCo replay and
shortens the sweep and the cyclicity study (for CI); its JSON has the same keys, with ``null``
for what was skipped. ``--physics`` adds the MuJoCo replay to a quick run (about 2 s a path).
Progress goes to stderr.

Set-up (also written into the report):
- the seed's three paths sampled every 0.2 s (101 samples over 20 s, the loop closed): the
  seed's ROS node sent one point per 0.2 s, and a 0.2 s grid lines up with the controllers'
  ticks; every method plans the same samples;
- mmplan: exact tracking, 0.1 mm position and 0.5 deg orientation tolerance, cyclic;
  ``mmplan_fine`` plans the same paths sampled every 40 ms (501 samples);
- execution: :mod:`evaluation.execution` with the base controller at 50 Hz, the arm's spline
  controller at 500 Hz (cubic through mmplan's positions and velocities, as its answer sends
  them; quintic through the baselines' positions, velocities and accelerations), errors
  against the seed's analytic paths at the same instants;
- fidelity of mmplan's plans: :mod:`evaluation.controller` (errors between samples, the
  MiR-ramped base, singularity margins) and :mod:`evaluation.physics` (MuJoCo tracking, joint
  torques against the ratings), against the analytic paths at 1 kHz;
- figures: world frame, equal scale on every axis, the robot drawn from Pinocchio FK.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from evaluation.baselines.ik_per_waypoint import solve_ik_per_waypoint
from evaluation.baselines.thesis_slsqp import solve_thesis_slsqp
from evaluation.controller import ARM_RATE_HZ as REPLAY_RATE_HZ
from evaluation.controller import (
    PlanMotion,
    Reference,
    replay_controllers,
    tool_kinematics,
)
from evaluation.execution import Execution, replay_result
from robots.spec import get_robot
from solver.base_commands import command_stream
from solver.problem import OrientationMode, PlanningProblem, Tracking, TrackingMode, Weights
from solver.result import PlanResult
from solver.trajectories import TOOL_DOWN_ROTATION, ellipse, horizontal_circle, infinity, triangle

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from mpl_toolkits.mplot3d import Axes3D

TRAJECTORIES: dict[str, Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]] = {
    "ellipse": ellipse, "infinity": infinity, "triangle": triangle}
METHODS = ("mmplan", "mmplan_fine", "thesis_slsqp", "ik_per_waypoint")
# What each method's waypoints carry to the arm's controller (evaluation.execution): mmplan's
# answer positions and velocities (the cubic reproduces its held accelerations exactly), the
# baselines' the accelerations at their waypoints too (the seed's quintic).
ACCEL = {"mmplan": "none", "mmplan_fine": "none", "thesis_slsqp": "point",
         "ik_per_waypoint": "point"}
N_SEED_GRID = 101  # 0.2 s over 20 s
N_FINE_GRID = 501  # 40 ms
POSITION_TOLERANCE_M = 1e-4
BASE_RATE_HZ = 50.0
ARM_RATE_HZ = 500.0

# The seed's Gazebo columns (Tables 5.1-5.3): mean, max, RMSE per axis x, y, z, metres.
SEED_SIM = {
    "ellipse": {"mean_m": [0.018, 0.007, 0.001], "max_m": [0.041, 0.017, 0.003],
                "rmse_m": [0.023, 0.009, 0.001]},
    "infinity": {"mean_m": [0.038, 0.002, 0.019], "max_m": [0.088, 0.004, 0.041],
                 "rmse_m": [0.046, 0.003, 0.021]},
    "triangle": {"mean_m": [0.010, 0.001, 0.003], "max_m": [0.037, 0.011, 0.015],
                 "rmse_m": [0.013, 0.003, 0.004]},
}
# The seed's code re-run on a 2-core machine: seconds and SLSQP iterations.
SEED_RUN = {"ellipse": (30.9, 370), "infinity": (42.1, 490), "triangle": (36.8, 412)}
# mmplan's weights weigh time integrals (per (m/s)^2 s) against a tracking weight w3 = 1e4 per
# m^2 s, not the seed's per-sample sums, so the seed's w2 = 20 .. 200 does not transfer: past
# w2 ~ 100 the tracking penalty no longer dominates and the plan gives up accuracy instead of
# base motion. Ten values over the range where tracking stays within about a millimetre.
SWEEP_W2 = tuple(float(w) for w in np.geomspace(0.1, 100.0, 10))
KEYS = ("solve_time_s", "iterations", "max_position_error_m", "rmse_position_m",
        "max_orientation_error_deg", "smoothness", "min_manipulability",
        "max_lateral_velocity_mps", "joint_limit_violation_rad", "executed")


def log(msg: str) -> None:
    print(f"[report] {msg}", file=sys.stderr, flush=True)


# ---- problems -----------------------------------------------------------------------------
def seed_problem(name: str, n_samples: int = N_SEED_GRID, *,
                 tracking: Tracking | None = None, weights: Weights | None = None
                 ) -> PlanningProblem:
    t, p, o = TRAJECTORIES[name](n_samples=n_samples)
    # The samples alone (between_samples off): the seed is measured against its analytic
    # path, from which the 0.2 s chords of the ellipse lie up to 1.2 mm, twelve times the
    # 0.1 mm tolerance; 'auto' would follow the chords instead (0.19 mm off them between
    # samples, 1.26 mm off the analytic path: measured at the fourteenth session).
    return PlanningProblem(t_s=t, positions_world_m=p, orientations_xyzw=o, cyclic=True,
                           tracking=tracking or Tracking(position_tolerance_m=
                                                         POSITION_TOLERANCE_M,
                                                         between_samples="off"),
                           weights=weights or Weights())


def dense_reference(name: str, duration_s: float = 20.0) -> np.ndarray:
    """The analytic path at the arm controller's instants (the generators are closed-form)."""
    m = int(round(duration_s * ARM_RATE_HZ)) + 1
    t, p, _ = TRAJECTORIES[name](n_samples=m)
    assert np.allclose(t, np.arange(m) / ARM_RATE_HZ)
    return p


def closed_trajectories() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Ten closed paths for the cyclicity study (the seed's three and seven more)."""
    n = N_SEED_GRID
    return {
        "ellipse": ellipse(n_samples=n),
        "infinity": infinity(n_samples=n),
        "triangle": triangle(n_samples=n),
        "small_ellipse": ellipse(center_m=(0.1, 0.4, 1.3), semi_x_m=0.5, semi_z_m=0.2,
                                 n_samples=n),
        "far_ellipse": ellipse(center_m=(0.5, 0.7, 1.2), semi_x_m=0.6, semi_z_m=0.25,
                               n_samples=n),
        "slow_ellipse": ellipse(semi_x_m=1.2, duration_s=30.0, n_samples=151),
        "small_infinity": infinity(center_m=(0.0, 0.3, 1.3), semi_x_m=0.3, semi_z_m=0.2,
                                   n_samples=n),
        "square": triangle(vertices_m=((0.0, 0.4, 1.1), (0.6, 0.4, 1.1), (0.6, 0.4, 1.6),
                                       (0.0, 0.4, 1.6)), n_samples=n),
        "floor_circle": horizontal_circle(center_m=(0.0, 0.0, 0.5), radius_m=0.8,
                                          duration_s=30.0, n_samples=151,
                                          rotation=TOOL_DOWN_ROTATION),
        "table_circle": horizontal_circle(center_m=(1.0, 0.5, 0.9), radius_m=0.4,
                                          duration_s=20.0, n_samples=n),
    }


# ---- running the methods ------------------------------------------------------------------
def run_mmplan(problem: PlanningProblem) -> PlanResult:
    from solver.solve import plan

    return plan(problem)


def _rmse_norm(rmse_axes: list[float]) -> float:
    return float(math.sqrt(sum(r * r for r in rmse_axes)))


def method_entry(result: PlanResult, execution: Execution | None, seed: dict | None
                 ) -> dict[str, object]:
    """The JSON record of one method on one trajectory (the issue's keys plus context)."""
    m = result.metrics
    assert m is not None
    entry: dict[str, object] = {
        "success": bool(result.success), "status": str(result.status.value),
        "message": result.message, "n_samples": int(result.t_s.size),
        "solve_time_s": float(result.solve_time_s), "build_time_s": float(result.build_time_s),
        "total_time_s": float(result.build_time_s + result.solve_time_s),
        "iterations": int(result.iterations),
        "max_position_error_m": float(m.position_error_norm_max_m),
        "rmse_position_m": _rmse_norm(m.position_error_rmse_m),
        "planned": {"mean_m": m.position_error_mean_m, "max_m": m.position_error_max_m,
                    "rmse_m": m.position_error_rmse_m},
        "max_orientation_error_deg": float(m.orientation_error_max_deg),
        "smoothness": float(m.smoothness),
        "min_manipulability": float(m.manipulability_min),
        "mean_manipulability": float(m.manipulability_mean),
        "max_lateral_velocity_mps": float(m.max_lateral_velocity_m_s),
        "joint_limit_violation_rad": float(m.joint_limit_violation_rad),
        "peak_qdot_rad_s": float(max(m.peak_qdot_rad_s)),
        "base_path_length_m": float(m.base_path_length_m),
        "base_rotation_rad": float(m.base_rotation_rad),
        "cyclic_residual": m.cyclic_residual,
        # the planner's own clearance check (None when it checked none, or an older planner)
        "clearance_min_m": getattr(m, "clearance_min_m", None),
    }
    if execution is not None:
        ex: dict[str, object] = dict(execution.summary())
        if seed is not None:
            ratio = [min(seed[k][i] / max(getattr(execution, k)[i], 1e-12)
                         for k in ("mean_m", "max_m")) for i in range(3)]
            ex["improvement_over_seed_sim"] = ratio  # per axis, the worse of mean and max
            ex["beats_seed_sim_10x"] = bool(min(ratio) >= 10.0)
        entry["executed"] = ex
    return entry


def skipped_entry(reason: str) -> dict[str, object]:
    entry: dict[str, object] = {k: None for k in KEYS}
    entry["executed"] = {"mean_m": None, "max_m": None, "rmse_m": None}
    entry["skipped"] = reason
    return entry


def failed_entry(result: PlanResult) -> dict[str, object]:
    """The record of a method that returned no trajectory: its status, message and times."""
    entry = skipped_entry(f"no trajectory ({result.status.value})")
    entry.update({"success": False, "status": str(result.status.value),
                  "message": result.message, "n_samples": int(result.t_s.size),
                  "solve_time_s": float(result.solve_time_s),
                  "build_time_s": float(result.build_time_s),
                  "iterations": int(result.iterations)})
    return entry


@dataclass
class Run:
    problem: PlanningProblem
    result: PlanResult
    execution: Execution


def run_trajectory(name: str, quick: bool, physics: bool = False
                   ) -> tuple[dict[str, object], dict[str, Run]]:
    ref = dense_reference(name)
    seed = SEED_SIM[name]
    problem = seed_problem(name)
    runs: dict[str, Run] = {}
    out: dict[str, object] = {}

    def execute(method: str, prob: PlanningProblem, res: PlanResult) -> None:
        if not res.has_trajectory:  # nothing to replay or draw: the table says why
            out[method] = failed_entry(res)
            log(f"{name} {method}: {res.status.value}, no trajectory: {res.message}")
            return
        t0 = time.perf_counter()
        ex = replay_result(prob, res, accel=ACCEL[method], base_rate_hz=BASE_RATE_HZ,
                           arm_rate_hz=ARM_RATE_HZ, reference_positions=ref)
        runs[method] = Run(prob, res, ex)
        out[method] = method_entry(res, ex, seed)
        log(f"{name} {method}: {res.status.value}, {res.iterations} iterations, "
            f"{res.solve_time_s:.2f} s; executed max error "
            f"{[round(v * 1e3, 3) for v in ex.max_m]} mm ({time.perf_counter() - t0:.1f} s)")

    log(f"{name}: mmplan on {problem.t_s.size} samples")
    mm = run_mmplan(problem)
    # mmplan's own samples: the request's and any it inserted between them (the thesis'
    # method and the replays' reference are the request's interpolant either way).
    mm_problem = mm.problem or problem
    execute("mmplan", mm_problem, mm)
    t0 = time.perf_counter()
    fid = fidelity_entry(name, mm_problem, mm, physics)
    out["mmplan"]["fidelity"] = fid  # type: ignore[index]
    log(f"{name} mmplan fidelity{' and physics' if physics else ''}: between samples "
        f"{_f(fid.get('between_samples_max_m'), 1e3)} mm, ramped base "
        f"{_f(fid.get('ramped_base_max_m'), 1e3)} mm ({time.perf_counter() - t0:.1f} s)")
    if quick:
        out["mmplan_fine"] = skipped_entry("--quick")
        out["thesis_slsqp"] = skipped_entry("--quick")
    else:
        fine = seed_problem(name, N_FINE_GRID)
        log(f"{name}: mmplan_fine on {fine.t_s.size} samples")
        fine_plan = run_mmplan(fine)
        execute("mmplan_fine", fine_plan.problem or fine, fine_plan)
        log(f"{name}: thesis_slsqp (99 Bernstein coefficients, SLSQP, maxiter 600)")
        execute("thesis_slsqp", problem, solve_thesis_slsqp(problem, label=name))
    if mm.has_trajectory:
        log(f"{name}: ik_per_waypoint on mmplan's base path")
        ik = solve_ik_per_waypoint(mm_problem, mm.base_pose_world, mm.base_cmd,
                                   q_seed=mm.q_rad[0], progress=True, label=name)
        execute("ik_per_waypoint", mm_problem, ik)
    else:
        out["ik_per_waypoint"] = skipped_entry("mmplan has no base path to follow")
    slsqp = out["thesis_slsqp"]
    speed: dict[str, object] = {
        "seed_code_time_s": SEED_RUN[name][0], "seed_code_iterations": SEED_RUN[name][1],
        "vs_seed_code": SEED_RUN[name][0] / max(mm.build_time_s + mm.solve_time_s, 1e-9)}
    if isinstance(slsqp, dict) and slsqp.get("solve_time_s") is not None:
        speed["vs_thesis_slsqp"] = float(slsqp["solve_time_s"]) / max(  # type: ignore[arg-type]
            mm.build_time_s + mm.solve_time_s, 1e-9)
    else:
        speed["vs_thesis_slsqp"] = None
    out["speedup"] = speed
    out["seed_simulation"] = seed
    return out, runs


def weight_sweep(values: tuple[float, ...]) -> list[dict[str, object]]:
    """mmplan in weighted mode on the ellipse for several w2 (the seed's Figs. 5.1, 5.3a)."""
    rows = []
    for w2 in values:
        problem = seed_problem("ellipse", tracking=Tracking(mode=TrackingMode.WEIGHTED),
                               weights=Weights(base_motion=w2))
        res = run_mmplan(problem)
        if not res.has_trajectory:
            rows.append({"w2": w2, "status": res.status.value, "iterations": res.iterations,
                         "solve_time_s": res.solve_time_s, "base_path_length_m": None,
                         "smoothness": None, "peak_qddot_rad_s2": None,
                         "max_position_error_m": None})
            log(f"sweep w2 = {w2:.3g}: {res.status.value}, no trajectory")
            continue
        m = res.metrics
        rows.append({"w2": w2, "status": res.status.value, "iterations": res.iterations,
                     "solve_time_s": res.solve_time_s,
                     "base_path_length_m": m.base_path_length_m, "smoothness": m.smoothness,
                     "peak_qddot_rad_s2": max(m.peak_qddot_rad_s2),
                     "max_position_error_m": m.position_error_norm_max_m})
        log(f"sweep w2 = {w2:.3g}: {res.status.value}, {res.iterations} iterations, base path "
            f"{m.base_path_length_m:.3f} m, smoothness {m.smoothness:.3f}")
    return rows


def sweep_claim(rows: list[dict[str, object]]) -> dict[str, object]:
    """The seed's claim over the planned rows of the sweep: more w2, shorter base path and
    more arm work (None throughout when fewer than two w2 were planned)."""
    planned = [r for r in rows if r["base_path_length_m"] is not None]
    if len(planned) < 2:
        return {"base_path_first_m": None, "base_path_last_m": None, "smoothness_first": None,
                "smoothness_last": None, "base_path_monotone": None, "holds": None}
    paths = [float(r["base_path_length_m"]) for r in planned]  # type: ignore[arg-type]
    smooth = [float(r["smoothness"]) for r in planned]  # type: ignore[arg-type]
    return {"base_path_first_m": paths[0], "base_path_last_m": paths[-1],
            "smoothness_first": smooth[0], "smoothness_last": smooth[-1],
            "base_path_monotone": bool(all(b <= a + 1e-6 for a, b in zip(paths, paths[1:],
                                                                         strict=False))),
            "holds": bool(paths[-1] < paths[0] and smooth[-1] > smooth[0])}


def cyclic_residuals(res: PlanResult, accel: str) -> dict[str, float | None]:
    """First-minus-last of joint positions, velocities and accelerations (max over joints)."""
    if not res.has_trajectory:
        return {"q_rad": None, "qdot_rad_s": None, "qddot_rad_s2": None}
    q, qd, qdd = res.q_rad, res.qdot_rad_s, res.qddot_rad_s2
    # mmplan holds qddot over each interval: the acceleration arriving at t_N is row N-1,
    # the one leaving t_0 row 0. The baselines give the acceleration at each stamp.
    a_end = qdd[-2] if accel == "zoh" else qdd[-1]
    return {"q_rad": float(np.max(np.abs(q[-1] - q[0]))),
            "qdot_rad_s": float(np.max(np.abs(qd[-1] - qd[0]))),
            "qddot_rad_s2": float(np.max(np.abs(a_end - qdd[0])))}


def cyclicity(n_paths: int, with_slsqp: bool) -> list[dict[str, object]]:
    rows = []
    for name, (t, p, o) in list(closed_trajectories().items())[:n_paths]:
        problem = PlanningProblem(t_s=t, positions_world_m=p, orientations_xyzw=o, cyclic=True,
                                  tracking=Tracking(position_tolerance_m=POSITION_TOLERANCE_M,
                                                    between_samples="off"))
        mm = run_mmplan(problem)
        row: dict[str, object] = {"trajectory": name, "n_samples": int(t.size),
                                  "mmplan": {"status": mm.status.value,
                                             **cyclic_residuals(mm, "zoh")}}
        if with_slsqp:
            sl = solve_thesis_slsqp(problem, progress=False)
            row["thesis_slsqp"] = {"status": sl.status.value, **cyclic_residuals(sl, "point")}
        else:
            row["thesis_slsqp"] = {"status": "skipped", "q_rad": None, "qdot_rad_s": None,
                                   "qddot_rad_s2": None}
        log(f"cyclicity {name}: mmplan {row['mmplan']}")
        rows.append(row)
    return rows


# ---- execution fidelity (evaluation.controller, evaluation.physics) -----------------------
def plan_motion(problem: PlanningProblem, result: PlanResult) -> PlanMotion:
    """mmplan's plan as the service's answer carries it, for the controller and physics replays.

    The answer's JointTrajectory points are the plan's samples with positions and velocities
    only (``app/convert.ros_messages``), so the JointTrajectoryController interpolates cubics;
    the base commands are the answer's stream (``solver.base_commands``: 50 Hz ramps shaped
    for the plan's base acceleration limits). World frame, SI.
    """
    lim = problem.limits
    assert lim is not None
    stream = command_stream(np.asarray(result.t_s, dtype=float),
                            np.asarray(result.base_cmd, dtype=float), lim.v_accel_max_m_s2,
                            lim.omega_accel_max_rad_s2)
    return PlanMotion(
        robot=problem.robot.spec.name, t_s=result.t_s, q_rad=result.q_rad,
        qd_rad_s=result.qdot_rad_s, qdd_rad_s2=result.qddot_rad_s2,
        base_pose_world=result.base_pose_world, base_cmd_world=result.base_cmd,
        ros_t_s=result.t_s, ros_q_rad=result.q_rad, ros_qd_rad_s=result.qdot_rad_s,
        ros_qdd_rad_s2=None, stream_t_s=stream.t_s,
        stream_cmd=np.column_stack([stream.v_m_s, stream.omega_rad_s]))


def sampled_reference(problem: PlanningProblem) -> Reference:
    """The request as the service sees it: its own samples (not those a plan inserted on its
    interpolant, which leave it as it is, nor free knots: untracked), linear (slerp) between
    them."""
    mode = OrientationMode(problem.orientation)
    own = ~problem.inserted_mask
    rotations = None if mode is OrientationMode.FREE else problem.target_rotations()[own]
    return Reference(t_s=problem.t_s[own], positions_world_m=problem.positions_world_m[own],
                     rotations_world=rotations, mode=mode.value,
                     position_tolerance_m=problem.tracking.position_tolerance_m,
                     orientation_tolerance_deg=problem.tracking.orientation_tolerance_deg)


def analytic_reference(name: str, problem: PlanningProblem, duration_s: float = 20.0
                       ) -> Reference:
    """The seed's closed-form path at the replays' 1 kHz: between samples the true path, not
    the chord between two samples (which cuts the ellipse's tight ends by up to ~0.3 mm)."""
    m = int(round(duration_s * REPLAY_RATE_HZ)) + 1
    t, p, o = TRAJECTORIES[name](n_samples=m)
    dense = PlanningProblem(t_s=t, positions_world_m=p, orientations_xyzw=o,
                            robot=problem.robot, orientation=problem.orientation,
                            tracking=problem.tracking)
    return sampled_reference(dense)


def fidelity_entry(name: str, problem: PlanningProblem, result: PlanResult, physics: bool
                   ) -> dict[str, object]:
    """Execution fidelity of mmplan's plan (issue 12's columns); the full replays' summaries
    are kept under ``controller`` and ``physics``. Metres, degrees, newton metres."""
    if not result.has_trajectory:
        return {"skipped": f"no trajectory ({result.status.value})"}
    motion = plan_motion(problem, result)
    true_path = analytic_reference(name, problem)
    ctrl = replay_controllers(motion, true_path)
    chord = replay_controllers(motion, sampled_reference(problem)).tracking_controller
    sing = ctrl.singularities
    out: dict[str, object] = {
        "reference": f"the seed's analytic path at {REPLAY_RATE_HZ:g} Hz",
        "points_rule": ctrl.points_rule,
        "between_samples_max_m": ctrl.tracking_controller.position_error_between_max_m,
        "t_between_samples_max_s": ctrl.tracking_controller.t_position_error_between_max_s,
        "between_samples_orientation_max_deg":
            ctrl.tracking_controller.orientation_error_between_max_deg,
        "between_samples_vs_chords_max_m": chord.position_error_between_max_m,
        "ramped_base_max_m": ctrl.tracking_controller_ramped_base.position_error_between_max_m,
        "ramped_base_lag_max_m": ctrl.base_lag_ramped_max_m,
        "wrist_abs_sin_q5_min": sing.wrist_abs_sin_q5_min,
        "elbow_abs_sin_q3_min": sing.elbow_abs_sin_q3_min,
        "shoulder_distance_min_m": sing.shoulder_distance_min_m,
        "det_j_min": sing.manipulability_min, "t_det_j_min_s": sing.t_manipulability_min_s,
        "acceleration_sign_flip_run_max": ctrl.acceleration_sign_flip_run_max,  # chattering
        "controller": ctrl.summary(), "physics": None}
    if physics:
        from evaluation.physics import replay_physics  # MuJoCo only when asked for

        out["physics"] = physics_columns(replay_physics(motion, true_path).summary())
    return out


def physics_columns(summary: dict[str, object]) -> dict[str, object]:
    """The MuJoCo replay's summary plus peak torque over rating per joint."""
    peaks = np.asarray(summary["torque_max_nm"], dtype=float)
    ratings = np.asarray(summary["torque_ratings_nm"], dtype=float)
    tracking = summary["tracking"]
    assert isinstance(tracking, dict)
    return {**summary, "torque_to_rating": (peaks / ratings).tolist(),
            "max_position_error_m": tracking["position_error_between_max_m"],
            "max_orientation_error_deg": tracking["orientation_error_between_max_deg"]}


# ---- machine ------------------------------------------------------------------------------
def machine_info() -> dict[str, object]:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import casadi
    import scipy

    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "casadi": casadi.__version__}


# ---- plots --------------------------------------------------------------------------------
COLORS = {"desired": "k", "mmplan": "tab:blue", "mmplan_fine": "tab:cyan",
          "thesis_slsqp": "tab:red", "ik_per_waypoint": "tab:green"}
ROBOT_INSTANTS = 4  # robots drawn per path figure, evenly over the plan
UR_JOINT_LABELS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")


def joint_labels(result: PlanResult) -> list[str]:
    """The plan's joint names without the ``_joint`` suffix (UR names when it gives none)."""
    names = list(result.joint_names) or list(UR_JOINT_LABELS)
    return [n.removesuffix("_joint") for n in names]


def link_origins_world(robot: str, q_rad: np.ndarray, base_pose_world: np.ndarray
                       ) -> tuple[list[str], np.ndarray, list[tuple[int, int]]]:
    """The URDF's link origins (n, 3) in the world (m) at joint angles ``q_rad`` on the base
    pose (x, y, phi), their names and the parent-child edges between them: a stick figure.

    Pinocchio FK on the replays' own model (evaluation.controller) rather than the viewer's
    ``app.viewer.scene.link_origins_world``: evaluation does not import the service, and that
    one takes a plan answer JSON, which the report does not build.
    """
    model = tool_kinematics(robot).model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q_rad, dtype=float))
    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    index = {frame_id: k for k, frame_id in enumerate(bodies)}
    edges = []
    for frame_id in bodies:
        parent = model.frames[frame_id].parentFrame
        while parent not in index and parent != 0:  # up through the joints between links
            parent = model.frames[parent].parentFrame
        if parent in index:
            edges.append((index[parent], index[frame_id]))
    origins_base = np.array([data.oMf[i].translation for i in bodies])
    return ([model.frames[i].name for i in bodies],
            _base_to_world(origins_base, base_pose_world), edges)


def _base_to_world(points_base_m: np.ndarray, base_pose_world: np.ndarray) -> np.ndarray:
    """Points (n, 3) from the base frame to the world: turn by phi about z, shift by (x, y)."""
    x_m, y_m, phi_rad = (float(v) for v in base_pose_world)
    c, s = math.cos(phi_rad), math.sin(phi_rad)
    rot_z = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return points_base_m @ rot_z.T + np.array([x_m, y_m, 0.0])


@cache
def base_box_corners_base(robot: str) -> tuple[np.ndarray, ...]:
    """The corners (8, 3) of each box on the URDF's base body (the MiR100's body and the top
    module under the arm), in the base frame (m): from the URDF's collision shapes."""
    _, geometry = pin.buildModelsFromUrdf(str(get_robot(robot).urdf_path),
                                          geometry_types=pin.GeometryType.COLLISION)
    boxes = []
    for geom in geometry.geometryObjects:
        if geom.parentJoint != 0 or type(geom.geometry).__name__ != "Box":
            continue
        corners_local = BOX_CORNER_SIGNS * np.asarray(geom.geometry.halfSide)
        boxes.append(corners_local @ geom.placement.rotation.T + geom.placement.translation)
    return tuple(boxes)


# Corner k of a box: signs of x, y, z; two corners share an edge when one sign differs.
BOX_CORNER_SIGNS = np.array([[sx, sy, sz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
BOX_EDGES = tuple((a, b) for a in range(8) for b in range(a + 1, 8)
                  if np.count_nonzero(BOX_CORNER_SIGNS[a] != BOX_CORNER_SIGNS[b]) == 1)


def base_box_edges_world(robot: str, base_pose_world: np.ndarray) -> np.ndarray:
    """The base's box edges (12 per box, each 2 x 3) in the world (m); the MiR100 body's
    bottom edges outline its footprint on the floor."""
    edges = []
    for corners in base_box_corners_base(robot):
        world = _base_to_world(corners, base_pose_world)
        edges += [[world[a], world[b]] for a, b in BOX_EDGES]
    return np.array(edges).reshape(-1, 2, 3)


def robot_instants(n_samples: int, count: int = ROBOT_INSTANTS) -> list[int]:
    """Sample indices at which to draw the robot: evenly spread, the last one left out (a
    cyclic plan ends where it starts)."""
    return sorted({int(k) for k in np.linspace(0, n_samples - 1, count + 1)[:-1].round()})


@dataclass(frozen=True)
class View:
    """A 2-D projection of the world: which axes (0 = x, 1 = y, 2 = z) and its title."""

    axes: tuple[int, int]
    title: str


FRONT_VIEW = View((0, 2), "front view (x–z)")
TOP_VIEW = View((0, 1), "top view (x–y; arrows: base heading)")


def _draw_robot(ax: Axes | Axes3D, robot: str, result: PlanResult, k: int, color: object,
                view: View | None) -> np.ndarray:
    """The robot at sample k (stick figure and body box) on a 3-D axes (``view`` None) or a
    2-D projection; returns the points drawn, for the axes' limits."""
    _, origins, edges = link_origins_world(robot, result.q_rad[k], result.base_pose_world[k])
    box = base_box_edges_world(robot, result.base_pose_world[k])
    arm_edges = [(a, b) for a, b in edges if a != 0]  # the root's edge would cut through the box
    dims = (0, 1, 2) if view is None else view.axes
    for seg in box:
        ax.plot(*(seg[:, d] for d in dims), color=color, lw=0.8, alpha=0.7)
    for a, b in arm_edges:
        seg = origins[[a, b]]
        ax.plot(*(seg[:, d] for d in dims), color=color, lw=2.4, solid_capstyle="round",
                zorder=3)
    joints = origins[1:]
    ax.plot(*(joints[:, d] for d in dims), "o", color=color, ms=3, zorder=3)
    return np.vstack([origins, box.reshape(-1, 3)])


def _equal_3d(ax: Axes3D, points_m: np.ndarray, pad_m: float = 0.05) -> None:
    """Limits around the points and a box aspect from their ranges: one metre is as long on
    every axis."""
    lo, hi = points_m.min(axis=0) - pad_m, points_m.max(axis=0) + pad_m
    lo[2] = min(lo[2], 0.0)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))


def plot_paths(name: str, runs: dict[str, Run], out: Path) -> str:
    """3-D, front and top views: the desired path dashed over the executed ones, mmplan's base
    path and the robot at a few instants (world frame, metres)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig = plt.figure(figsize=(16, 6.2))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d", computed_zorder=False)
    views = [(fig.add_subplot(1, 3, 2), FRONT_VIEW), (fig.add_subplot(1, 3, 3), TOP_VIEW)]
    first = next(iter(runs.values()))
    des = first.execution.desired_position_world_m
    drawn = [des]
    for method in ("thesis_slsqp", "mmplan"):
        if method not in runs:
            continue
        ee, base = runs[method].execution.ee_position_world_m, runs[method].result.base_pose_world
        # mmplan's band is wide and pale so that the desired path stays visible on top of it
        style = ({"lw": 5, "alpha": 0.45} if method == "mmplan" else {"lw": 1.4, "alpha": 0.9})
        label = f"{method} end effector (executed)"
        ax3.plot(ee[:, 0], ee[:, 1], ee[:, 2], color=COLORS[method], label=label, zorder=1,
                 **style)
        ax3.plot(base[:, 0], base[:, 1], np.zeros(len(base)), color=COLORS[method], ls=":",
                 lw=1.5, label=f"{method} base path", zorder=1)
        for ax, view in views:
            i, j = view.axes
            ax.plot(ee[:, i], ee[:, j], color=COLORS[method], zorder=1, **style)
            ax.plot(base[:, i], base[:, j] if j < 2 else np.zeros(len(base)),
                    color=COLORS[method], ls=":", lw=1.5, zorder=1)
        drawn.append(ee)
    if "mmplan" in runs:
        drawn += _draw_robots(ax3, views, runs["mmplan"])
    ax3.plot(des[:, 0], des[:, 1], des[:, 2], color="k", ls="--", lw=1.2, label="desired",
             zorder=5)
    for ax, view in views:
        i, j = view.axes
        ax.plot(des[:, i], des[:, j], color="k", ls="--", lw=1.2, zorder=5)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]" if j == 2 else "y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_title(view.title, fontsize=10)
    _equal_3d(ax3, np.vstack(drawn))
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title(f"{name}: world frame, equal scale", fontsize=10)
    ax3.view_init(elev=22, azim=-60)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):  # fewer ticks: the equal scale packs them
        axis.set_major_locator(MaxNLocator(4))
    entries = sorted(zip(*ax3.get_legend_handles_labels(), strict=True),
                     key=lambda e: _legend_rank(e[1]))
    fig.legend(*zip(*entries, strict=True), loc="lower center", ncol=5, fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1), w_pad=4.0)  # room for the 3-D axes' z label
    fname = f"path_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def _legend_rank(label: str) -> tuple[int, str]:
    """The legend's order: desired, mmplan, the baseline, then the robots by time."""
    for rank, prefix in enumerate(("desired", "mmplan", "thesis_slsqp", "robot")):
        if label.startswith(prefix):
            return rank, label if prefix != "robot" else f"{float(label.split()[-2]):08.2f}"
    return 9, label


def _draw_robots(ax3: Axes3D, views: list[tuple[Axes, View]], run: Run) -> list[np.ndarray]:
    """mmplan's robot at :func:`robot_instants` on every axes, labelled with its time."""
    import matplotlib.pyplot as plt

    res = run.result
    robot = run.problem.robot.spec.name
    picked = robot_instants(res.t_s.size)
    colors = plt.get_cmap("plasma")(np.linspace(0.05, 0.75, len(picked)))
    drawn = []
    for k, color in zip(picked, colors, strict=True):
        drawn.append(_draw_robot(ax3, robot, res, k, color, None))
        ax3.plot([], [], color=color, lw=2.4, label=f"robot at t = {res.t_s[k]:.1f} s")
        for ax, view in views:
            _draw_robot(ax, robot, res, k, color, view)
        base = res.base_pose_world[k]
        top = views[1][0]
        top.quiver(base[0], base[1], math.cos(base[2]), math.sin(base[2]), color=color,
                   scale=12, width=0.006, zorder=4)
    return drawn


def plot_joints(name: str, run: Run, out: Path) -> str:
    """mmplan's joint angles [rad], speeds [rad/s] and singularity margins over time [s]."""
    import matplotlib.pyplot as plt

    res = run.result
    labels = joint_labels(res)
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for j, label in enumerate(labels):
        axes[0].plot(res.t_s, res.q_rad[:, j], lw=1.2, label=label)
        axes[1].plot(res.t_s, res.qdot_rad_s[:, j], lw=1.2, label=label)
    axes[0].set_ylabel("joint angle q [rad]")
    axes[1].set_ylabel("joint speed q̇ [rad/s]")
    axes[2].semilogy(res.t_s, np.abs(np.sin(res.q_rad[:, 4])) + 1e-9, lw=1.2,
                     label=f"|sin q5| ({labels[4]}; 0: wrist singularity)")
    axes[2].semilogy(res.t_s, np.abs(np.sin(res.q_rad[:, 2])) + 1e-9, lw=1.2,
                     label=f"|sin q3| ({labels[2]}; 0: elbow singularity)")
    axes[2].set_ylabel("singularity margin [1]")
    axes[0].set_title(f"{name}: mmplan's joints at its {res.t_s.size} samples", fontsize=10)
    axes[0].legend(ncol=6, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.04))
    axes[2].legend(fontsize=7, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fname = f"joints_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def plot_accelerations(name: str, runs: dict[str, Run], out: Path) -> str:
    """Joint accelerations [rad/s²] over time [s] per method, by UR joint name."""
    import matplotlib.pyplot as plt

    methods = [m for m in ("mmplan", "thesis_slsqp", "ik_per_waypoint") if m in runs]
    fig, axes = plt.subplots(len(methods), 1, figsize=(10, 2.7 * len(methods)), sharex=True,
                             squeeze=False)
    for ax, method in zip(axes[:, 0], methods, strict=True):
        r = runs[method].result
        for j, label in enumerate(joint_labels(runs[methods[0]].result)):
            if ACCEL[method] == "none":  # held over each interval: a step plot is the truth
                ax.step(r.t_s, r.qddot_rad_s2[:, j], where="post", lw=1, label=label)
            else:
                ax.plot(r.t_s, r.qddot_rad_s2[:, j], lw=1, label=label)
        ax.set_ylabel("q̈ [rad/s²]")
        ax.set_title(f"{name}: joint accelerations, {method}", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(ncol=6, fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fname = f"qddot_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def plot_errors(name: str, runs: dict[str, Run], out: Path) -> str:
    """Executed end-effector error per world axis [mm] over time [s], log scale."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for method in METHODS:
        if method not in runs:
            continue
        ex = runs[method].execution
        for i, ax in enumerate(axes):
            ax.semilogy(ex.t_s, 1e3 * np.abs(ex.error_m[:, i]) + 1e-4, color=COLORS[method],
                        lw=0.8, label=method)
    for i, (ax, axis) in enumerate(zip(axes, "xyz", strict=True)):
        ax.axhline(1e3 * SEED_SIM[name]["mean_m"][i], color="gray", ls="--", lw=1,
                   label="seed sim. mean")
        ax.axhline(1e3 * SEED_SIM[name]["max_m"][i], color="gray", ls=":", lw=1,
                   label="seed sim. max")
        ax.set_ylabel(f"|e_{axis}| [mm]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_title(f"{name}: executed end-effector error per world axis (50 Hz base, "
                      "500 Hz arm)", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=6, fontsize=8, frameon=False)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fname = f"error_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def plot_sweep(rows: list[dict[str, object]], out: Path) -> str:
    """Base path [m], smoothness [rad²/s³] and iterations against w2 (log scale)."""
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    w2 = [r["w2"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key, label in zip(axes, ("base_path_length_m", "smoothness", "iterations"),
                              ("base path length [m]", "smoothness ∫‖q̈‖² dt [rad²/s³]",
                               "Ipopt iterations [count]"), strict=True):
        ax.plot(w2, [math.nan if r[key] is None else r[key] for r in rows], "o-")
        ax.set_xscale("log")
        if key == "iterations":
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("w2, base motion weight [per (m/s)² s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    fig.suptitle("ellipse, weighted mode: raising w2 moves work from the base to the arm",
                 fontsize=10)
    fig.tight_layout()
    fname = "sweep_w2.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


# ---- markdown -----------------------------------------------------------------------------
def _f(x: object, scale: float = 1.0, digits: int = 3) -> str:
    if x is None:
        return "—"
    if isinstance(x, float | int):
        v = float(x) * scale
        if v != 0 and (abs(v) < 10 ** (-digits) or abs(v) >= 1e5):
            return f"{v:.2e}"
        return f"{v:.{digits}f}"
    return str(x)


def _axes(v: object, scale: float = 1e3) -> str:
    if v is None:
        return "—"
    return " / ".join(_f(x, scale) for x in v)  # type: ignore[union-attr]


def _fidelity_value(entry: dict, *keys: str) -> object:
    """``entry['mmplan']['fidelity'][keys...]``, None where anything on the way is missing."""
    value: object = (entry.get("mmplan") or {}).get("fidelity")
    for key in keys:
        if not isinstance(value, dict):
            return None
        value = value.get(key)
    return value


FIDELITY_ROWS: tuple[tuple[str, tuple[str, ...], float, int], ...] = (
    # label, keys under mmplan.fidelity, scale, digits
    ("JTC interpolation of the answer's points", ("points_rule",), 1.0, 0),
    ("max ‖e‖ between samples, JTC + 50 Hz base [mm]", ("between_samples_max_m",), 1e3, 3),
    ("… at [s]", ("t_between_samples_max_s",), 1.0, 3),
    ("… against the chords between the samples [mm]", ("between_samples_vs_chords_max_m",),
     1e3, 3),
    ("max orientation error between samples [deg]",
     ("between_samples_orientation_max_deg",), 1.0, 3),
    ("max ‖e‖, MiR-ramped base (2.0 m/s², 2.5 rad/s²) [mm]", ("ramped_base_max_m",), 1e3, 3),
    ("ramped base behind the planned arcs, max [mm]", ("ramped_base_lag_max_m",), 1e3, 3),
    ("min \\|sin q5\\| (wrist) [1]", ("wrist_abs_sin_q5_min",), 1.0, 4),
    ("min \\|sin q3\\| (elbow) [1]", ("elbow_abs_sin_q3_min",), 1.0, 4),
    ("min wrist distance from the shoulder plane [mm]", ("shoulder_distance_min_m",), 1e3, 2),
    ("min \\|det J\\| (6 × 6 tool Jacobian) [m³]", ("det_j_min",), 1.0, 4),
    ("longest run of sign-flipping joint accelerations [intervals]",
     ("acceleration_sign_flip_run_max",), 1.0, 0),
    ("physics: max ‖e‖ [mm]", ("physics", "max_position_error_m"), 1e3, 3),
    ("physics: max orientation error [deg]", ("physics", "max_orientation_error_deg"), 1.0, 3),
    ("physics: tool from the plan's own motion, max [mm]", ("physics", "tool_vs_plan_max_m"),
     1e3, 3),
    ("physics: peak torque / rating, worst joint [%]", ("physics", "torque_to_rating_max"),
     100.0, 1),
)


def fidelity_markdown(report: dict) -> list[str]:
    """The fidelity section: one column per seed path, then the torques per joint."""
    names = list(report["trajectories"])
    entries = [report["trajectories"][n] for n in names]
    physics = report["settings"].get("physics")
    L = ["", "## Execution fidelity of mmplan's plans", "",
         "mmplan's plan as the service answers it (JointTrajectory points with positions "
         "and velocities; the held base commands), replayed by "
         "`evaluation.controller` at 1 kHz: the JointTrajectoryController's interpolation of "
         "the points, a diff-drive controller ticking at 50 Hz (exact unicycle arcs) or with "
         "the MiR driver's acceleration ramps; errors against the seed's analytic path at "
         "every millisecond (samples and between them), and once against the straight chords "
         "between the request's samples (what `python -m evaluation.fidelity` measures on "
         "an answer). Singularity margins along the continuous joint motion. "
         + ("Physics: `evaluation.physics` in MuJoCo (UR5e inertias, inverse-dynamics "
            "feed-forward servos at 10 Hz bandwidth, the ramped base driven by computed "
            "torque), torques against the UR5e ratings."
            if physics else "Physics skipped (`--quick`; add `--physics`)."), "",
         "| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for label, keys, scale, digits in FIDELITY_ROWS:
        cells = [_f(_fidelity_value(e, *keys), scale, digits) for e in entries]
        L.append(f"| {label} | " + " | ".join(cells) + " |")
    if physics:
        L += ["", "Peak joint torque in MuJoCo [Nm] against the UR5e rating [Nm] (share of "
              "the rating):", "",
              "| joint | rating [Nm] | " + " | ".join(names) + " |",
              "|---|---|" + "---|" * len(names)]
        rating = next((r for r in (_fidelity_value(e, "physics", "torque_ratings_nm")
                                   for e in entries) if isinstance(r, list)), None)
        for j, joint in enumerate(UR_JOINT_LABELS):
            cells = []
            for e in entries:
                peak = _fidelity_value(e, "physics", "torque_max_nm")
                share = _fidelity_value(e, "physics", "torque_to_rating")
                cells.append("—" if not isinstance(peak, list) or not isinstance(share, list)
                             else f"{_f(peak[j], digits=2)} ({100 * share[j]:.1f} %)")
            rated = _f(rating[j], digits=0) if isinstance(rating, list) else "—"
            L.append(f"| {joint} | {rated} | " + " | ".join(cells) + " |")
    return L


def write_markdown(report: dict, figures: dict[str, list[str]], out: Path) -> None:
    L: list[str] = []
    quick = report["settings"]["quick"]
    L.append("# mmplan against the seed: tracking, execution, weights, cyclicity")
    L.append("")
    L.append(f"Generated by `mmplan report --out {out.name}{' --quick' if quick else ''}` on "
             f"{report['generated']} in {report['elapsed_s']:.0f} s. Machine: "
             f"{report['machine']['cpu']}, {report['machine']['cores']} cores, "
             f"{report['machine']['platform']}; Python {report['machine']['python']}, CasADi "
             f"{report['machine']['casadi']}, SciPy {report['machine']['scipy']}.")
    if quick:
        L.append("")
        L.append("**Quick mode**: the SLSQP baseline and the fine-grid plans were skipped, the "
                 "sweep and the cyclicity study shortened.")
    s = report["settings"]
    L += ["", "## Set-up", "",
          f"- Paths: the seed's ellipse, infinity symbol and triangle, 20 s, sampled every "
          f"0.2 s ({s['n_samples']} samples; the seed's node also sent one point per 0.2 s). "
          "Orientation held at the seed's R = [[-1,0,0],[0,0,1],[0,1,0]]; cyclic plans.",
          f"- **mmplan**: exact tracking within {s['position_tolerance_m'] * 1e3:g} mm and "
          f"{s['orientation_tolerance_deg']:g} deg, Ipopt. **mmplan_fine**: the same paths "
          f"sampled every 40 ms ({s['n_samples_fine']} samples).",
          "- **thesis_slsqp**: the seed's method (9 variables × 11 Bernstein coefficients = "
          "99, its cost and weights, SLSQP maxiter 600 from zero), exact CasADi gradients "
          "instead of autograd. Same 0.2 s samples.",
          "- **ik_per_waypoint**: the seed's KDL comparison: mmplan's base path fixed, "
          "Newton-Raphson pose IK per waypoint from the previous solution, finite differences.",
          f"- **Execution** (the seed's \"simulation\" columns, without Gazebo): base commands "
          f"held and sampled by a {s['base_rate_hz']:g} Hz base controller, exact unicycle "
          f"arcs; joints as ros2_control's JointTrajectoryController interpolates them at "
          f"{s['arm_rate_hz']:g} Hz: mmplan's positions and velocities (as its answer sends "
          f"them) by cubics, which reproduce its held accelerations exactly, the baselines' "
          f"positions, velocities and accelerations by quintics; "
          "forward kinematics (Pinocchio) against the seed's analytic paths at the same "
          "instants. Ideal joint and wheel tracking, no velocity lag.",
          "- Errors are in millimetres, per axis x / y / z, unless stated.",
          "- Figures: world frame, metres, equal scale on every axis; the desired path "
          "dashed black over the executed ones; mmplan's robot (link origins from Pinocchio "
          "FK of the URDF, the MiR100 body as a box) at four instants."]
    for name, entry in report["trajectories"].items():
        L += ["", f"## {name}", ""]
        seed = entry["seed_simulation"]
        L.append("| | " + " | ".join(METHODS) + " | seed sim. |")
        L.append("|---|" + "---|" * (len(METHODS) + 1))

        def row(label: str, fn: Callable[[dict], str], seed_val: str = "",
                entry: dict = entry, lines: list[str] = L) -> None:
            cells = [fn(entry[m]) for m in METHODS]
            lines.append(f"| {label} | " + " | ".join(cells) + f" | {seed_val} |")

        row("status", lambda e: e.get("status") or e.get("skipped", "—"))
        row("samples", lambda e: _f(e.get("n_samples"), digits=0))
        row("solve time [s]", lambda e: _f(e["solve_time_s"], digits=2),
            _f(SEED_RUN[name][0], digits=1))
        row("build time [s]", lambda e: _f(e.get("build_time_s"), digits=2))
        row("iterations", lambda e: _f(e["iterations"], digits=0), str(SEED_RUN[name][1]))
        row("planned mean error [mm]", lambda e: _axes((e.get("planned") or {}).get("mean_m")))
        row("planned max error [mm]", lambda e: _axes((e.get("planned") or {}).get("max_m")))
        row("planned max ‖e‖ [mm]", lambda e: _f(e["max_position_error_m"], 1e3))
        row("planned RMSE ‖e‖ [mm]", lambda e: _f(e["rmse_position_m"], 1e3))
        row("max orientation error [deg]", lambda e: _f(e["max_orientation_error_deg"], 1, 2))
        row("**executed mean [mm]**", lambda e: _axes(e["executed"]["mean_m"]),
            _axes(seed["mean_m"]))
        row("**executed max [mm]**", lambda e: _axes(e["executed"]["max_m"]),
            _axes(seed["max_m"]))
        row("executed RMSE [mm]", lambda e: _axes(e["executed"]["rmse_m"]),
            _axes(seed["rmse_m"]))
        row("gain over seed sim. (worst axis)", lambda e: (
            _f(min(e["executed"]["improvement_over_seed_sim"]), digits=1) + "×"
            if e["executed"].get("improvement_over_seed_sim") else "—"))
        row("smoothness ∫‖qddot‖² dt", lambda e: _f(e["smoothness"]))
        row("manipulability min / mean", lambda e: (
            f"{_f(e['min_manipulability'], digits=4)} / "
            f"{_f(e.get('mean_manipulability'), digits=4)}"
            if e["min_manipulability"] is not None else "—"))
        row("peak joint speed [rad/s]", lambda e: _f(e.get("peak_qdot_rad_s"), digits=2))
        row("base path length [m]", lambda e: _f(e.get("base_path_length_m"), digits=2))
        row("max lateral base velocity [m/s]", lambda e: _f(e["max_lateral_velocity_mps"]))
        row("joint-limit violation [rad]", lambda e: _f(e["joint_limit_violation_rad"]))
        row("min clearance, planner's model [mm]", lambda e: _f(e.get("clearance_min_m"), 1e3,
                                                                 1))
        sp = entry["speedup"]
        L += ["", f"Speed-up of mmplan (build + solve) over the seed's code as re-run "
              f"({sp['seed_code_time_s']} s): **{sp['vs_seed_code']:.0f}×**; over the "
              f"reimplemented thesis_slsqp in this run: "
              f"{_f(sp['vs_thesis_slsqp'], digits=2)}×.", ""]
        for fig in figures.get(name, []):
            L.append(f"![{fig}]({fig})")
    L += fidelity_markdown(report)
    L += ["", "## Weight sweep (weighted mode, ellipse)", "",
          "| w2 | status | iterations | solve time [s] | base path [m] | smoothness | "
          "peak qddot [rad/s²] | max ‖e‖ [mm] |", "|---|---|---|---|---|---|---|---|"]
    for r in report["weight_sweep"]:
        L.append(f"| {r['w2']:.3g} | {r['status']} | {r['iterations']} | "
                 f"{_f(r['solve_time_s'], digits=2)} | {_f(r['base_path_length_m'])} | "
                 f"{_f(r['smoothness'])} | {_f(r['peak_qddot_rad_s2'], digits=2)} | "
                 f"{_f(r['max_position_error_m'], 1e3, 2)} |")
    sw = report["weight_sweep_claim"]
    verdict = {True: "holds", False: "does not hold", None: "cannot be judged"}[sw["holds"]]
    L += ["", f"The seed's claim, that raising w2 moves work from the base to the arm: base "
          f"path {_f(sw['base_path_first_m'])} → {_f(sw['base_path_last_m'])} m, smoothness "
          f"{_f(sw['smoothness_first'])} → {_f(sw['smoothness_last'])}: **{verdict}** "
          f"(base path monotone non-increasing: {sw['base_path_monotone']}). The seed also saw "
          "more iterations at higher w2; see the iteration column.", "",
          "![sweep](sweep_w2.png)", "",
          "## Cyclicity over closed paths", "",
          "Residuals first minus last sample, max over joints (for mmplan the acceleration "
          "arriving at t_N against the one leaving t_0).", "",
          "| path | samples | mmplan status | q [rad] | qdot [rad/s] | qddot [rad/s²] | "
          "SLSQP status | q [rad] | qdot [rad/s] | qddot [rad/s²] |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["cyclicity"]:
        a, b = r["mmplan"], r["thesis_slsqp"]
        L.append(f"| {r['trajectory']} | {r['n_samples']} | {a['status']} | "
                 f"{_f(a['q_rad'])} | {_f(a['qdot_rad_s'])} | {_f(a['qddot_rad_s2'])} | "
                 f"{b['status']} | {_f(b['q_rad'])} | {_f(b['qdot_rad_s'])} | "
                 f"{_f(b['qddot_rad_s2'])} |")
    L += ["", "## Findings", ""] + [f"- {x}" for x in report["findings"]]
    (out / "report.md").write_text("\n".join(L) + "\n")


def findings(report: dict) -> list[str]:
    """Sentences computed from the numbers (so they stay true when the numbers change)."""
    out = []
    for name, entry in report["trajectories"].items():
        for method in ("mmplan", "mmplan_fine"):
            ex = entry[method]["executed"]
            if ex.get("improvement_over_seed_sim") is None:
                continue
            worst = min(ex["improvement_over_seed_sim"])
            out.append(f"{name}, {method}: executed error below the seed's simulation columns "
                       f"by {worst:.1f}× on the worst axis "
                       f"({'meets' if worst >= 10 else 'misses'} the 10× target).")
        sl = entry["thesis_slsqp"]
        if sl.get("max_orientation_error_deg") is not None:
            out.append(f"{name}, thesis_slsqp: max orientation error "
                       f"{sl['max_orientation_error_deg']:.1f} deg ({sl['status']}): the "
                       "trace/skew residual vanishes for every 180-degree rotation, and the "
                       "seed's target is one.")
        out += fidelity_findings(name, entry["mmplan"])
        mm = entry["mmplan"]
        if mm["min_manipulability"] is not None and mm["min_manipulability"] < 1e-3:
            out.append(f"{name}, mmplan: min manipulability {mm['min_manipulability']:.1e}: "
                       "the top of the seed's path (z 1.8 m) needs the arm almost stretched, "
                       "next to the elbow singularity.")
    return out


def fidelity_findings(name: str, mm: dict) -> list[str]:
    """Sentences on mmplan's between-sample, ramped-base and physics numbers."""
    fid = mm.get("fidelity") or {}
    if fid.get("between_samples_max_m") is None or mm.get("max_position_error_m") is None:
        return []
    between, at = fid["between_samples_max_m"], mm["max_position_error_m"]
    out = [f"{name}, mmplan: between its samples the executed tool is up to "
           f"{between * 1e3:.2f} mm off the seed's path (t = {fid['t_between_samples_max_s']:.2f}"
           f" s), {between / max(at, 1e-12):.1f}× its {at * 1e3:.3f} mm at the samples; on the "
           f"MiR-ramped base {fid['ramped_base_max_m'] * 1e3:.2f} mm."]
    phys = fid.get("physics")
    if phys:
        worst = int(np.argmax(phys["torque_to_rating"]))
        out.append(f"{name}, mmplan in MuJoCo: tool within {phys['max_position_error_m'] * 1e3:.2f}"
                   f" mm of the path; peak torque {100 * phys['torque_to_rating_max']:.0f} % of "
                   f"the rating ({UR_JOINT_LABELS[worst]}, "
                   f"{phys['torque_max_nm'][worst]:.1f} Nm).")
    return out


# ---- main ---------------------------------------------------------------------------------
def build_report(out: Path, quick: bool, physics: bool | None = None) -> dict:
    """Run everything and write the report; ``physics`` (default: not ``quick``) adds the
    MuJoCo replay of mmplan's plans."""
    physics = (not quick) if physics is None else physics
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    report: dict = {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "machine": machine_info(),
        "settings": {"quick": quick, "physics": physics, "n_samples": N_SEED_GRID,
                     "n_samples_fine": N_FINE_GRID,
                     "position_tolerance_m": POSITION_TOLERANCE_M,
                     "orientation_tolerance_deg": Tracking().orientation_tolerance_deg,
                     "base_rate_hz": BASE_RATE_HZ, "arm_rate_hz": ARM_RATE_HZ,
                     "base_lag_s": 0.0},
        "trajectories": {},
    }
    figures: dict[str, list[str]] = {}
    for name in TRAJECTORIES:
        entry, runs = run_trajectory(name, quick, physics)
        report["trajectories"][name] = entry
        figures[name] = trajectory_figures(name, runs, out)
    values = SWEEP_W2 if not quick else SWEEP_W2[::3]
    sweep = weight_sweep(values)
    report["weight_sweep"] = sweep
    report["weight_sweep_claim"] = sweep_claim(sweep)
    plot_sweep(sweep, out)
    report["cyclicity"] = cyclicity(10 if not quick else 3, with_slsqp=not quick)
    report["findings"] = findings(report)
    report["elapsed_s"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    write_markdown(report, figures, out)
    log(f"wrote {out / 'report.md'} and {out / 'report.json'} in {report['elapsed_s']:.0f} s")
    return report


def trajectory_figures(name: str, runs: dict[str, Run], out: Path) -> list[str]:
    """The PNGs of one path: whichever of the methods left a trajectory to draw."""
    if not runs:
        return []
    figures = [plot_paths(name, runs, out)]
    if "mmplan" in runs:
        figures.append(plot_joints(name, runs["mmplan"], out))
    return figures + [plot_accelerations(name, runs, out), plot_errors(name, runs, out)]


def _json_default(x: object) -> object:
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not serialisable: {type(x).__name__}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="mmplan report", description=(
        "Reproduce the seed's evaluation (tracking tables, execution check, weight sweep, "
        "cyclicity, plots) for mmplan and the baselines; writes report.md, report.json and "
        "PNG figures."))
    parser.add_argument("--out", required=True, type=Path, help="output directory")
    parser.add_argument("--quick", action="store_true",
                        help="skip the SLSQP baseline, the fine grid and the MuJoCo replay; "
                        "shorter sweep (CI)")
    parser.add_argument("--physics", action=argparse.BooleanOptionalAction, default=None,
                        help="the MuJoCo replay of mmplan's plans (default: on, off with "
                        "--quick)")
    args = parser.parse_args(argv)
    build_report(args.out, args.quick, args.physics)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
