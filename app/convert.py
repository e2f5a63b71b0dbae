"""Translation only: a :class:`PlanRequest` to the core's :class:`PlanningProblem`, and a
:class:`PlanResult` to the JSON answer (including its ROS 2 message layouts). No planning here.
"""

from __future__ import annotations

import json
import math
import pickle
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.errors import error_body, invalid_field
from app.errors import field_loc as field_loc  # re-exported: app/cli.py imports it from here
from app.schemas import PlanRequest
from robots.spec import RobotSpec, get_robot
from solver.problem import (
    Boundary,
    FixedStart,
    OrientationMode,
    PlanningProblem,
    ProblemError,
    Tracking,
    TrackingMode,
    Weights,
)
from solver.result import PlanResult

_NS = 1_000_000_000
MAX_DURATION_S = 1e6  # ~11.6 days: longer is no motion plan, and its sums lose precision


def request_to_problem(req: PlanRequest, *, max_samples: int, max_solve_time_s: float
                       ) -> PlanningProblem:
    """The core's problem for ``req``. Raises ProblemError (422) or UnknownRobotError (404)."""
    spec = get_robot(req.robot)
    traj = req.trajectory
    n = len(traj.times)
    if n > max_samples:
        raise ProblemError("trajectory.times",
                           f"too many samples: {n} > {max_samples} (the server's max_samples)")
    span = traj.times[-1] - traj.times[0]
    if span > MAX_DURATION_S:
        raise ProblemError("trajectory.times",
                           f"spans {span:.6g} s; at most {MAX_DURATION_S:g} s can be planned")
    for name, rows in (("positions", traj.positions), ("orientations", traj.orientations)):
        if rows is not None and len(rows) != n:
            raise ProblemError(f"trajectory.{name}",
                               f"needs one row per time stamp: {len(rows)} rows for {n} times")

    weights = Weights()
    if req.weights is not None:
        weights = Weights(**{**weights.__dict__, **req.weights.model_dump(exclude_none=True)})
    tracking = Tracking()
    if req.tracking is not None:
        given = req.tracking.model_dump(exclude_none=True)
        if "mode" in given:
            given["mode"] = TrackingMode(given["mode"])
        tracking = Tracking(**{**tracking.__dict__, **given})
    limits = None
    if req.limits is not None:
        overrides = req.limits.model_dump(exclude_none=True)
        for key, value in overrides.items():
            if isinstance(value, list) and len(value) != spec.n_joints:
                raise ProblemError(f"limits.{key}",
                                   f"needs {spec.n_joints} values (one per joint) or one "
                                   f"number, got {len(value)}")
        limits = spec.limits.override(**overrides)
    start = None
    if req.start is not None and (req.start.base is not None or req.start.joints is not None):
        start = FixedStart(
            base_pose_world=tuple(req.start.base) if req.start.base is not None else None,
            q_rad=tuple(req.start.joints) if req.start.joints is not None else None)
    budget = max_solve_time_s if req.max_solve_time_s is None else min(req.max_solve_time_s,
                                                                        max_solve_time_s)
    extra: dict[str, Any] = {}
    if req.max_iterations is not None:
        extra["max_iterations"] = req.max_iterations
    return PlanningProblem(
        t_s=np.asarray(traj.times, dtype=float),
        positions_world_m=np.asarray(traj.positions, dtype=float),
        orientations_xyzw=(None if traj.orientations is None
                           else np.asarray(traj.orientations, dtype=float)),
        robot=spec.name,
        orientation=None if req.orientation is None else OrientationMode(req.orientation),
        cyclic=req.cyclic,
        boundary=Boundary(req.boundary),
        start=start,
        weights=weights,
        tracking=tracking,
        limits=limits,
        max_solve_time_s=float(budget),
        **extra,
    )


def duration(seconds: float) -> dict[str, int]:
    """builtin_interfaces/Duration of a non-negative time in seconds."""
    total_ns = int(round(max(0.0, float(seconds)) * _NS))
    return {"sec": total_ns // _NS, "nanosec": total_ns % _NS}


def _rows(a: np.ndarray | None) -> list[list[float]]:
    if a is None:
        return []
    return np.asarray(a, dtype=float).tolist()


def _finite_or_none(x: Any) -> Any:
    """JSON has no NaN or Inf: map them to null, recursively."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, (np.floating, np.integer)):
        return _finite_or_none(x.item())
    if isinstance(x, np.ndarray):
        return _finite_or_none(x.tolist())
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def solver_info(result: PlanResult) -> dict[str, Any]:
    return {"iterations": int(result.iterations), "ipopt_status": str(result.ipopt_status),
            "build_time_s": float(result.build_time_s),
            "solve_time_s": float(result.solve_time_s),
            "guess_time_s": float(result.guess_time_s),
            "objective": None if result.objective is None else float(result.objective)}


def _status_value(status: Any) -> str:
    return str(getattr(status, "value", status))


_URDF_ROOT = re.compile(r"<link\s+name=\"([^\"]+)\"")


def base_frame(spec: RobotSpec) -> str:
    """The URDF's first link: the base frame on the floor (base_footprint for the MiR100)."""
    try:
        match = _URDF_ROOT.search(spec.urdf_path.read_text())
    except OSError:
        match = None
    return match.group(1) if match else "base_footprint"


def ros_messages(result: PlanResult, joint_names: list[str], frame_id: str) -> dict[str, Any]:
    """The plan as a trajectory_msgs/JointTrajectory and timed geometry_msgs/Twist commands.

    time_from_start is measured from the first time stamp of the request.
    """
    t = np.asarray(result.t_s, dtype=float)
    t_rel = t - t[0]
    q, qd, qdd = (np.asarray(a, dtype=float) for a in
                  (result.q_rad, result.qdot_rad_s, result.qddot_rad_s2))
    points = [{"positions": q[k].tolist(), "velocities": qd[k].tolist(),
               "accelerations": qdd[k].tolist(), "effort": [],
               "time_from_start": duration(t_rel[k])} for k in range(t.size)]
    cmd = np.asarray(result.base_cmd, dtype=float)
    twists = [{"time_from_start": duration(t_rel[k]),
               "twist": {"linear": {"x": float(cmd[k, 0]), "y": 0.0, "z": 0.0},
                         "angular": {"x": 0.0, "y": 0.0, "z": float(cmd[k, 1])}}}
              for k in range(t.size)]
    return {"joint_trajectory": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                                 "joint_names": joint_names, "points": points},
            "base_commands": twists, "base_frame_id": frame_id}


def diagnostics(result: PlanResult) -> list[dict[str, Any]]:
    return [_finite_or_none(d.as_dict()) for d in result.diagnostics]


@dataclass
class PlanOutcome:
    """What a worker sends back: the HTTP status, the JSON body, and fields for the log line;
    with a plan, its warm-start data (pickled, opaque to the HTTP process)."""

    http_status: int
    body: bytes
    status: str
    iterations: int
    build_time_s: float
    solve_time_s: float
    warm_start: bytes | None = None
    warm_started: bool = False


def result_to_body(result: PlanResult, problem: PlanningProblem) -> tuple[int, dict[str, Any]]:
    """(HTTP status, JSON-ready dict) for a core result: 200 with the plan, or 422 saying why."""
    status = _status_value(result.status)
    if not result.success or not result.has_trajectory or result.base_cmd is None:
        return 422, error_body(status, result.message or f"no plan: {status}",
                               diagnostics=diagnostics(result), solver=solver_info(result))
    spec = get_robot(problem.robot)
    names = list(result.joint_names) or list(spec.arm_joints)
    metrics = result.metrics.as_dict() if result.metrics is not None else {}
    body = {
        "status": status,
        "message": result.message,
        "robot": spec.name,
        "joint_names": names,
        "times": np.asarray(result.t_s, dtype=float).tolist(),
        "joints": {"positions": _rows(result.q_rad), "velocities": _rows(result.qdot_rad_s),
                   "accelerations": _rows(result.qddot_rad_s2)},
        "base": {"poses": _rows(result.base_pose_world), "velocities": _rows(result.base_cmd)},
        "end_effector": {"positions": _rows(result.ee_position_world_m),
                         "orientations": _rows(result.ee_orientation_xyzw)},
        "metrics": metrics,
        "diagnostics": diagnostics(result),
        "solver": solver_info(result),
        "ros": ros_messages(result, names, base_frame(spec)),
    }
    return 200, _finite_or_none(body)


def plan_job(problem: PlanningProblem, warm_start: bytes | None = None,
             plan_id: str | None = None, note: str = "",
             max_warm_start_bytes: int = 0) -> PlanOutcome:
    """Run the core on ``problem`` and pack the answer; runs inside a solver worker process.

    ``warm_start``: a blob of an earlier outcome to start from; ``plan_id``: the id to give this
    plan, when its blob fits in ``max_warm_start_bytes`` (the outcome then carries the blob);
    ``note``: appended to the message.
    """
    # imported here: workers pay the CasADi import, not the server
    from solver.solve import plan
    from solver.transcription import StructureKey

    ws = pickle.loads(warm_start) if warm_start is not None else None  # noqa: S301 - our own
    notes = [note] if note else []
    if ws is not None and ws.key != StructureKey.of(problem):
        notes.append("warm start ignored: that plan has another shape (sample count, modes or "
                     "robot); planned cold")
        ws = None
    try:
        result = plan(problem, warm_start=ws)
    except ProblemError as exc:  # a check only the core can make (it names the field)
        invalid = invalid_field(exc.field, exc.reason)
        return PlanOutcome(http_status=invalid.http_status, body=dumps(invalid.body),
                           status=invalid.status,
                           iterations=0, build_time_s=0.0, solve_time_s=0.0)
    for text in notes:
        result.message += f" [{text}]"
    code, body = result_to_body(result, problem)
    blob = None
    if code == 200 and plan_id is not None and result.warm_start is not None:
        blob = pickle.dumps(result.warm_start, protocol=pickle.HIGHEST_PROTOCOL)
        if len(blob) <= max_warm_start_bytes:
            body["plan_id"] = plan_id  # only for a plan the server can keep
        else:
            blob = None
    return PlanOutcome(http_status=code, body=dumps(body), status=_status_value(result.status),
                       iterations=int(result.iterations),
                       build_time_s=float(result.build_time_s),
                       solve_time_s=float(result.solve_time_s), warm_start=blob,
                       warm_started=result.warm_started)


def dumps(body: Any) -> bytes:
    return json.dumps(body, allow_nan=False, separators=(",", ":")).encode()
