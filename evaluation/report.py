"""The evaluation report: the seed's evidence (tables, weight sweep, cyclicity, plots) for mmplan
and the two baselines, measured in one run.

``python -m evaluation.report --out DIR [--quick]`` (or ``mmplan report``, ``make report``) writes
``DIR/report.md``, ``DIR/report.json`` and PNG figures. ``--quick`` skips the SLSQP baseline and
the fine-grid plans and shortens the sweep and the cyclicity study (for CI); its JSON has the
same keys, with ``null`` for what was skipped. Progress goes to stderr.

Set-up (also written into the report):
- the seed's three paths sampled every 0.2 s (101 samples over 20 s, the loop closed): the
  seed's ROS node sent one point per 0.2 s, and a 0.2 s grid lines up with the controllers'
  ticks; every method plans the same samples;
- mmplan: exact tracking, 0.1 mm position and 0.5 deg orientation tolerance, cyclic;
  ``mmplan_fine`` plans the same paths sampled every 40 ms (501 samples);
- execution: :mod:`evaluation.execution` with the base controller at 50 Hz, the arm's spline
  controller at 500 Hz, errors against the seed's analytic paths at the same instants.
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
from pathlib import Path

import numpy as np

from evaluation.baselines.ik_per_waypoint import solve_ik_per_waypoint
from evaluation.baselines.thesis_slsqp import solve_thesis_slsqp
from evaluation.execution import Execution, replay_result
from solver.problem import PlanningProblem, Tracking, TrackingMode, Weights
from solver.result import PlanResult
from solver.trajectories import TOOL_DOWN_ROTATION, ellipse, horizontal_circle, infinity, triangle

TRAJECTORIES: dict[str, Callable[..., tuple[np.ndarray, np.ndarray, np.ndarray]]] = {
    "ellipse": ellipse, "infinity": infinity, "triangle": triangle}
METHODS = ("mmplan", "mmplan_fine", "thesis_slsqp", "ik_per_waypoint")
ACCEL = {"mmplan": "zoh", "mmplan_fine": "zoh", "thesis_slsqp": "point",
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
    return PlanningProblem(t_s=t, positions_world_m=p, orientations_xyzw=o, cyclic=True,
                           tracking=tracking or Tracking(position_tolerance_m=
                                                         POSITION_TOLERANCE_M),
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


@dataclass
class Run:
    problem: PlanningProblem
    result: PlanResult
    execution: Execution


def run_trajectory(name: str, quick: bool) -> tuple[dict[str, object], dict[str, Run]]:
    ref = dense_reference(name)
    seed = SEED_SIM[name]
    problem = seed_problem(name)
    runs: dict[str, Run] = {}
    out: dict[str, object] = {}

    def execute(method: str, prob: PlanningProblem, res: PlanResult) -> None:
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
    execute("mmplan", problem, mm)
    if quick:
        out["mmplan_fine"] = skipped_entry("--quick")
        out["thesis_slsqp"] = skipped_entry("--quick")
    else:
        fine = seed_problem(name, N_FINE_GRID)
        log(f"{name}: mmplan_fine on {fine.t_s.size} samples")
        execute("mmplan_fine", fine, run_mmplan(fine))
        log(f"{name}: thesis_slsqp (99 Bernstein coefficients, SLSQP, maxiter 600)")
        execute("thesis_slsqp", problem, solve_thesis_slsqp(problem, label=name))
    log(f"{name}: ik_per_waypoint on mmplan's base path")
    ik = solve_ik_per_waypoint(problem, mm.base_pose_world, mm.base_cmd, q_seed=mm.q_rad[0],
                               progress=True, label=name)
    execute("ik_per_waypoint", problem, ik)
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
        m = res.metrics
        assert m is not None
        rows.append({"w2": w2, "status": res.status.value, "iterations": res.iterations,
                     "solve_time_s": res.solve_time_s,
                     "base_path_length_m": m.base_path_length_m, "smoothness": m.smoothness,
                     "peak_qddot_rad_s2": max(m.peak_qddot_rad_s2),
                     "max_position_error_m": m.position_error_norm_max_m})
        log(f"sweep w2 = {w2:.3g}: {res.status.value}, {res.iterations} iterations, base path "
            f"{m.base_path_length_m:.3f} m, smoothness {m.smoothness:.3f}")
    return rows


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
                                  tracking=Tracking(position_tolerance_m=POSITION_TOLERANCE_M))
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


def plot_paths(name: str, runs: dict[str, Run], out: Path) -> str:
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    first = next(iter(runs.values()))
    des = first.execution.desired_position_world_m
    ax3.plot(des[:, 0], des[:, 1], des[:, 2], "k--", lw=1, label="desired")
    ax2.plot(des[:, 0], des[:, 1], "k--", lw=1, label="desired")
    for method in ("mmplan", "thesis_slsqp"):
        if method not in runs:
            continue
        r = runs[method].result
        ee, base = r.ee_position_world_m, r.base_pose_world
        c = COLORS[method]
        ax3.plot(ee[:, 0], ee[:, 1], ee[:, 2], color=c, lw=1.5, label=f"{method} end effector")
        ax3.plot(base[:, 0], base[:, 1], np.zeros(len(base)), color=c, ls=":",
                 label=f"{method} base")
        ax2.plot(ee[:, 0], ee[:, 1], color=c, lw=1.5, label=f"{method} end effector")
        ax2.plot(base[:, 0], base[:, 1], color=c, ls=":", label=f"{method} base")
        step = max(1, len(base) // 12)
        ax2.quiver(base[::step, 0], base[::step, 1], np.cos(base[::step, 2]),
                   np.sin(base[::step, 2]), color=c, scale=25, width=0.004)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.set_title(f"{name}: paths in 3-D")
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_title("top view (arrows: base heading)")
    ax2.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fname = f"path_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def plot_accelerations(name: str, runs: dict[str, Run], out: Path) -> str:
    import matplotlib.pyplot as plt

    methods = [m for m in ("mmplan", "thesis_slsqp", "ik_per_waypoint") if m in runs]
    fig, axes = plt.subplots(len(methods), 1, figsize=(10, 2.6 * len(methods)), sharex=True,
                             squeeze=False)
    for ax, method in zip(axes[:, 0], methods, strict=True):
        r = runs[method].result
        for j in range(r.qddot_rad_s2.shape[1]):
            if ACCEL[method] == "zoh":
                ax.step(r.t_s, r.qddot_rad_s2[:, j], where="post", lw=1, label=f"q{j + 1}")
            else:
                ax.plot(r.t_s, r.qddot_rad_s2[:, j], lw=1, label=f"q{j + 1}")
        ax.set_ylabel("qddot [rad/s²]")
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
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for method in METHODS:
        if method not in runs:
            continue
        ex = runs[method].execution
        for i, ax in enumerate(axes):
            ax.semilogy(ex.t_s, np.abs(ex.error_m[:, i]) + 1e-7, color=COLORS[method], lw=0.8,
                        label=method)
    for i, (ax, axis) in enumerate(zip(axes, "xyz", strict=True)):
        ax.axhline(SEED_SIM[name]["mean_m"][i], color="gray", ls="--", lw=1,
                   label="seed sim. mean")
        ax.axhline(SEED_SIM[name]["max_m"][i], color="gray", ls=":", lw=1, label="seed sim. max")
        ax.set_ylabel(f"|e_{axis}| [m]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_title(f"{name}: executed end-effector error per axis (50 Hz base, 500 Hz arm)",
                      fontsize=9)
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fname = f"error_{name}.png"
    fig.savefig(out / fname, dpi=110)
    plt.close(fig)
    return fname


def plot_sweep(rows: list[dict[str, object]], out: Path) -> str:
    import matplotlib.pyplot as plt

    w2 = [r["w2"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for ax, key, label in zip(axes, ("base_path_length_m", "smoothness", "iterations"),
                              ("base path length [m]", "smoothness ∫‖qddot‖² dt",
                               "Ipopt iterations"), strict=True):
        ax.plot(w2, [r[key] for r in rows], "o-")
        ax.set_xscale("log")
        ax.set_xlabel("w2 (base motion weight)")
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
          f"arcs; joints as ros2_control's JointTrajectoryController interpolates positions, "
          f"velocities and accelerations (quintic splines) at {s['arm_rate_hz']:g} Hz; "
          "forward kinematics (Pinocchio) against the seed's analytic paths at the same "
          "instants. Ideal joint and wheel tracking, no velocity lag.",
          "- Errors are in millimetres, per axis x / y / z, unless stated."]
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
        sp = entry["speedup"]
        L += ["", f"Speed-up of mmplan (build + solve) over the seed's code as re-run "
              f"({sp['seed_code_time_s']} s): **{sp['vs_seed_code']:.0f}×**; over the "
              f"reimplemented thesis_slsqp in this run: "
              f"{_f(sp['vs_thesis_slsqp'], digits=2)}×.", ""]
        for fig in figures.get(name, []):
            L.append(f"![{fig}]({fig})")
    L += ["", "## Weight sweep (weighted mode, ellipse)", "",
          "| w2 | status | iterations | solve time [s] | base path [m] | smoothness | "
          "peak qddot [rad/s²] | max ‖e‖ [mm] |", "|---|---|---|---|---|---|---|---|"]
    for r in report["weight_sweep"]:
        L.append(f"| {r['w2']:.3g} | {r['status']} | {r['iterations']} | "
                 f"{r['solve_time_s']:.2f} | {r['base_path_length_m']:.3f} | "
                 f"{r['smoothness']:.3f} | {r['peak_qddot_rad_s2']:.2f} | "
                 f"{r['max_position_error_m'] * 1e3:.2f} |")
    sw = report["weight_sweep_claim"]
    L += ["", f"The seed's claim, that raising w2 moves work from the base to the arm: base "
          f"path {sw['base_path_first_m']:.3f} → {sw['base_path_last_m']:.3f} m, smoothness "
          f"{sw['smoothness_first']:.3f} → {sw['smoothness_last']:.3f}: "
          f"**{'holds' if sw['holds'] else 'does not hold'}** "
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
        mm = entry["mmplan"]
        if mm["min_manipulability"] is not None and mm["min_manipulability"] < 1e-3:
            out.append(f"{name}, mmplan: min manipulability {mm['min_manipulability']:.1e}: "
                       "the top of the seed's path (z 1.8 m) needs the arm almost stretched, "
                       "next to the elbow singularity, and the plan keeps wrist 2 near 0.")
    return out


# ---- main ---------------------------------------------------------------------------------
def build_report(out: Path, quick: bool) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    report: dict = {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "machine": machine_info(),
        "settings": {"quick": quick, "n_samples": N_SEED_GRID, "n_samples_fine": N_FINE_GRID,
                     "position_tolerance_m": POSITION_TOLERANCE_M,
                     "orientation_tolerance_deg": Tracking().orientation_tolerance_deg,
                     "base_rate_hz": BASE_RATE_HZ, "arm_rate_hz": ARM_RATE_HZ,
                     "base_lag_s": 0.0},
        "trajectories": {},
    }
    figures: dict[str, list[str]] = {}
    for name in TRAJECTORIES:
        entry, runs = run_trajectory(name, quick)
        report["trajectories"][name] = entry
        figures[name] = [plot_paths(name, runs, out), plot_accelerations(name, runs, out),
                         plot_errors(name, runs, out)]
    values = SWEEP_W2 if not quick else SWEEP_W2[::3]
    sweep = weight_sweep(values)
    report["weight_sweep"] = sweep
    paths = [r["base_path_length_m"] for r in sweep]
    report["weight_sweep_claim"] = {
        "base_path_first_m": paths[0], "base_path_last_m": paths[-1],
        "smoothness_first": sweep[0]["smoothness"], "smoothness_last": sweep[-1]["smoothness"],
        "base_path_monotone": bool(all(b <= a + 1e-6 for a, b in zip(paths, paths[1:],
                                                                     strict=False))),
        "holds": bool(paths[-1] < paths[0] and sweep[-1]["smoothness"]
                      > sweep[0]["smoothness"])}
    plot_sweep(sweep, out)
    report["cyclicity"] = cyclicity(10 if not quick else 3, with_slsqp=not quick)
    report["findings"] = findings(report)
    report["elapsed_s"] = time.perf_counter() - t_start
    (out / "report.json").write_text(json.dumps(report, indent=2, default=_json_default) + "\n")
    write_markdown(report, figures, out)
    log(f"wrote {out / 'report.md'} and {out / 'report.json'} in {report['elapsed_s']:.0f} s")
    return report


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
                        help="skip the SLSQP baseline and the fine grid; shorter sweep (CI)")
    args = parser.parse_args(argv)
    build_report(args.out, args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
