"""The viewer's scene: everything the page draws, computed here from a plan (and its request).

All poses are in the world frame (metres; quaternions [x, y, z, w]). The robot's world pose is
the base pose (x, y, phi) as a turn by phi about z, the URDF root ``base_footprint`` on the floor
(z = 0). Pinocchio computes, for every drawn frame, the world pose of each of the model's joint
bodies (the base itself is body 0); geometry shapes, skeleton points and the tool frame are
given once in their body's frame, so the page places each one as ``body_pose * local_pose``.
That is the same product as Pinocchio's ``updateGeometryPlacements`` (a geometry's placement is
relative to its parent joint) with a payload of a few bodies per frame instead of every shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation, Slerp

# Playback needs no more than this: the page interpolates between frames.
MAX_FRAME_RATE_HZ = 25.0
MAX_FRAMES = 1500
# Plots draw at most this many points per series (a 20000-sample plan would be 2 MB of numbers).
MAX_SERIES_POINTS = 4000
# The MiR100's outline (0.89 m x 0.58 m), drawn on the floor when the URDF has no base geometry.
MIR100_FOOTPRINT_XY_M = (0.89, 0.58)
_DECIMALS = 5  # 10 um and 1e-5 of a quaternion: far below a pixel

Pose7 = list[float]  # [x, y, z, qx, qy, qz, qw]


def _pose7(placement: pin.SE3) -> Pose7:
    quat = pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w
    return [round(float(v), _DECIMALS) for v in (*placement.translation, *quat)]


def base_placement_world(base_pose: Any) -> pin.SE3:
    """The world pose of ``base_footprint`` for a base pose (x, y, phi): phi about world z."""
    x_m, y_m, phi_rad = (float(v) for v in base_pose)
    c, s = math.cos(phi_rad), math.sin(phi_rad)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rotation, np.array([x_m, y_m, 0.0]))


@dataclass
class RobotModel:
    """Pinocchio's kinematic model of a URDF and the primitive shapes to draw."""

    model: pin.Model
    geometry: pin.GeometryModel | None
    source: str  # "visual", "collision" or "none" (skeleton)


def load_robot_model(urdf_path: Path) -> RobotModel:
    """The model and its visual shapes (else its collision shapes, else none)."""
    path = str(urdf_path)
    for kind, gtype in (("visual", pin.GeometryType.VISUAL),
                        ("collision", pin.GeometryType.COLLISION)):
        try:
            model, geometry = pin.buildModelsFromUrdf(path, geometry_types=gtype)
        except (RuntimeError, ValueError):  # e.g. a mesh file that is not shipped
            continue
        if any(_shape(g) is not None for g in geometry.geometryObjects):
            return RobotModel(model, geometry, kind)
    return RobotModel(pin.buildModelFromUrdf(path), None, "none")


def _shape(geom: pin.GeometryObject) -> dict[str, Any] | None:
    """A box, cylinder or sphere as the page draws it (sizes in m); None for meshes."""
    shape = geom.geometry
    kind = type(shape).__name__
    if kind == "Box":
        return {"kind": "box", "size": [round(2 * float(v), _DECIMALS) for v in shape.halfSide]}
    if kind == "Cylinder":
        return {"kind": "cylinder", "radius": float(shape.radius),
                "length": 2 * float(shape.halfLength)}
    if kind == "Capsule":
        return {"kind": "capsule", "radius": float(shape.radius),
                "length": 2 * float(shape.halfLength)}
    if kind == "Sphere":
        return {"kind": "sphere", "radius": float(shape.radius)}
    return None


def _shapes(robot: RobotModel) -> list[dict[str, Any]]:
    if robot.geometry is None:
        return []
    out = []
    for geom in robot.geometry.geometryObjects:
        shape = _shape(geom)
        if shape is None:
            continue
        rgba = [round(float(v), 3) for v in geom.meshColor]
        out.append({**shape, "name": geom.name, "body": int(geom.parentJoint),
                    "link": robot.model.frames[geom.parentFrame].name,
                    "pose": _pose7(geom.placement), "rgba": rgba})
    return out


def _skeleton(model: pin.Model) -> dict[str, Any]:
    """Link origins in their body's frame and the parent-child edges between them."""
    links = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    index = {frame_id: k for k, frame_id in enumerate(links)}
    points, edges = [], []
    for frame_id in links:
        frame = model.frames[frame_id]
        points.append({"name": frame.name, "body": int(frame.parentJoint),
                       "pose": _pose7(frame.placement)})
        parent = frame.parentFrame
        while parent not in index and parent != 0:
            parent = model.frames[parent].parentFrame
        if parent in index and parent != frame_id:
            edges.append([index[parent], index[frame_id]])
    return {"points": points, "edges": edges}


def _footprint(shapes: list[dict[str, Any]]) -> dict[str, Any]:
    """The base's outline on the floor: its boxes' extent in x and y, else the MiR100's."""
    boxes = [s for s in shapes if s["kind"] == "box" and s["body"] == 0]
    if not boxes:
        return {"size_xy_m": list(MIR100_FOOTPRINT_XY_M), "center_xy_m": [0.0, 0.0]}
    lo = np.min([np.array(b["pose"][:2]) - np.array(b["size"][:2]) / 2 for b in boxes], axis=0)
    hi = np.max([np.array(b["pose"][:2]) + np.array(b["size"][:2]) / 2 for b in boxes], axis=0)
    return {"size_xy_m": [round(float(v), _DECIMALS) for v in hi - lo],
            "center_xy_m": [round(float(v), _DECIMALS) for v in (hi + lo) / 2]}


def frame_indices(t_s: np.ndarray, max_rate_hz: float = MAX_FRAME_RATE_HZ,
                  max_frames: int = MAX_FRAMES) -> list[int]:
    """Sample indices to draw: at most ``max_rate_hz`` and ``max_frames``, first and last kept."""
    if len(t_s) == 0:
        return []
    min_dt_s = 1.0 / max_rate_hz
    picked = [0]
    for k in range(1, len(t_s)):
        if t_s[k] - t_s[picked[-1]] >= min_dt_s * (1 - 1e-9):
            picked.append(k)
    if picked[-1] != len(t_s) - 1:
        picked.append(len(t_s) - 1)
    if len(picked) > max_frames:
        keep = np.unique(np.linspace(0, len(picked) - 1, max_frames).round().astype(int))
        picked = [picked[k] for k in keep]
    return picked


def _q_full(model: pin.Model, joint_names: list[str], q_row: Any) -> np.ndarray:
    """Pinocchio's configuration vector from the plan's joint values (matched by name)."""
    q = pin.neutral(model)
    for name, value in zip(joint_names, q_row, strict=True):
        q[model.joints[model.getJointId(name)].idx_q] = float(value)
    return q


def body_poses_world(robot: RobotModel, joint_names: list[str], q_rad: Any,
                     base_pose: Any) -> list[Pose7]:
    """World poses of the model's bodies (body 0 = base_footprint) at one configuration."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, _q_full(robot.model, joint_names, q_rad))
    base_w = base_placement_world(base_pose)
    return [_pose7(base_w * data.oMi[i]) for i in range(robot.model.njoints)]


def frame_position_world(robot: RobotModel, frame: str, joint_names: list[str], q_rad: Any,
                         base_pose: Any) -> np.ndarray:
    """A URDF frame's world position (m), straight from Pinocchio (no rounding)."""
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, _q_full(model, joint_names, q_rad))
    frame_id = model.getFrameId(frame)
    return (base_placement_world(base_pose) * data.oMf[frame_id]).translation.copy()


def _tool(robot: RobotModel, ee_frame: str) -> dict[str, Any]:
    frame = robot.model.frames[robot.model.getFrameId(ee_frame)]
    return {"frame": ee_frame, "body": int(frame.parentJoint), "pose": _pose7(frame.placement)}


def _stride(n: int, cap: int = MAX_SERIES_POINTS) -> int:
    return max(1, math.ceil(n / cap))


def _requested_at(plan_t_s: np.ndarray, request: dict[str, Any] | None
                  ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The request's positions (and quaternions) at the plan's time stamps: its own where the
    stamps match, else its interpolant (linear positions, slerp; a plan may insert samples
    between the request's, and a run-up's lie before them: clamped to its ends)."""
    traj = (request or {}).get("trajectory") or {}
    if not traj.get("positions") or not traj.get("times"):
        return None, None
    req_t_s = np.asarray(traj["times"], float)
    req_p = np.asarray(traj["positions"], float)
    quats = traj.get("orientations")
    if len(req_t_s) == len(plan_t_s) and np.allclose(req_t_s, plan_t_s, atol=1e-6):
        return req_p, (np.asarray(quats, float) if quats else None)
    p = np.column_stack([np.interp(plan_t_s, req_t_s, req_p[:, k]) for k in range(3)])
    if not quats or len(req_t_s) < 2:
        return p, None
    slerp = Slerp(req_t_s, Rotation.from_quat(np.asarray(quats, float)))
    return p, slerp(np.clip(plan_t_s, req_t_s[0], req_t_s[-1])).as_quat()


def _angle_deg(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """The rotation angle between unit quaternions, row by row (deg)."""
    dots = np.abs(np.sum(q_a / np.linalg.norm(q_a, axis=1, keepdims=True)
                         * q_b / np.linalg.norm(q_b, axis=1, keepdims=True), axis=1))
    return np.degrees(2 * np.arccos(np.clip(dots, 0.0, 1.0)))


def _clearance_series(plan: dict[str, Any], n: int) -> list[float] | None:
    """A per-sample clearance (m) when the plan has one (metrics.clearance_m or similar)."""
    for holder in (plan.get("metrics") or {}, plan):
        for key, value in holder.items():
            if "clearance" in key and isinstance(value, list) and len(value) == n:
                return [float(v) for v in value]
    return None


def _round(values: Any, decimals: int = _DECIMALS) -> Any:
    return np.round(np.asarray(values, float), decimals).tolist()


def series(plan: dict[str, Any], request: dict[str, Any] | None) -> dict[str, Any]:
    """Per-sample numbers for the plots and read-outs (decimated to MAX_SERIES_POINTS)."""
    t_s = np.asarray(plan["times"], float)
    step = _stride(len(t_s))
    out: dict[str, Any] = {"t_s": _round(t_s[::step], 4),
                           "q_rad": _round(np.asarray(plan["joints"]["positions"])[::step]),
                           "base_cmd": _round(np.asarray(plan["base"]["velocities"])[::step]),
                           "base_pose": _round(np.asarray(plan["base"]["poses"])[::step])}
    achieved = np.asarray(plan["end_effector"]["positions"], float)
    req_p, req_q = _requested_at(t_s, request)
    if req_p is not None:
        out["position_error_mm"] = _round(1e3 * np.linalg.norm(achieved - req_p, axis=1)[::step],
                                          4)
    achieved_q = plan["end_effector"].get("orientations")
    mode = (request or {}).get("orientation") or ("full" if req_q is not None else "free")
    if req_q is not None and achieved_q and mode == "full":
        out["orientation_error_deg"] = _round(
            _angle_deg(np.asarray(achieved_q, float), req_q)[::step], 4)
    clearance = _clearance_series(plan, len(t_s))
    if clearance is not None:
        out["clearance_m"] = _round(clearance[::step])
    return out


def _obstacles(request: dict[str, Any] | None) -> list[dict[str, Any]]:
    """The request's obstacles that the page can draw (box, sphere, upright cylinder)."""
    env = (request or {}).get("environment") or {}
    drawn = []
    for k, ob in enumerate(env.get("obstacles") or []):
        shape = ob.get("shape") or ob.get("type") or ob.get("kind")
        if shape in ("box", "sphere", "cylinder") and ob.get("center") is not None:
            drawn.append({"index": k, "shape": shape, "center": list(map(float, ob["center"])),
                          **{key: ob[key] for key in ("size", "yaw", "radius", "height", "name")
                             if ob.get(key) is not None}})
    return drawn


def _is_cyclic(plan: dict[str, Any], request: dict[str, Any] | None) -> bool:
    if request is not None and "cyclic" in request:
        return bool(request["cyclic"])
    return (plan.get("metrics") or {}).get("cyclic_residual") is not None


def _limits(robot_name: str, joint_names: list[str]) -> dict[str, Any] | None:
    from robots.spec import UnknownRobotError, get_robot

    try:
        lim = get_robot(robot_name).limits
    except UnknownRobotError:
        return None
    return {"q_min_rad": list(lim.q_min_rad), "q_max_rad": list(lim.q_max_rad),
            "v_forward_max_m_s": lim.v_forward_max_m_s,
            "v_backward_max_m_s": lim.v_backward_max_m_s, "omega_max_rad_s": lim.omega_max_rad_s}


def _default_tolerances() -> tuple[float, float] | None:
    """The planner's default tracking bounds (m, deg); None when the solver cannot be imported
    (the viewer draws without it)."""
    try:
        from solver.problem import Tracking
    except ImportError:
        return None
    default = Tracking()
    return default.position_tolerance_m, default.orientation_tolerance_deg


def _tolerances(request: dict[str, Any] | None) -> dict[str, float] | None:
    """The request's tracking bounds (mm, deg), the planner's defaults filled in; None when the
    request is unknown or tracks by weight (no bound)."""
    if request is None:
        return None
    tracking = request.get("tracking") or {}
    if tracking.get("mode", "exact") != "exact":
        return None
    position_m = tracking.get("position_tolerance_m")
    orientation_deg = tracking.get("orientation_tolerance_deg")
    if position_m is None or orientation_deg is None:
        default = _default_tolerances()
        if default is None:
            return None
        position_m = position_m if position_m is not None else default[0]
        orientation_deg = orientation_deg if orientation_deg is not None else default[1]
    return {"position_mm": 1e3 * float(position_m), "orientation_deg": float(orientation_deg)}


def _header(plan: dict[str, Any]) -> dict[str, Any]:
    metrics = plan.get("metrics") or {}
    keep = ("position_error_norm_max_m", "orientation_error_max_deg", "base_path_length_m",
            "clearance_min_m", "clearance_pair", "clearance_t_s", "cyclic_residual")
    return {"status": plan.get("status"), "message": plan.get("message"),
            "plan_id": plan.get("plan_id"), "solver": plan.get("solver") or {},
            "metrics": {k: metrics[k] for k in keep if metrics.get(k) is not None}}


class PlanDataError(ValueError):
    """The plan JSON lacks what the viewer draws (no trajectory: e.g. a failed plan)."""


def scene_data(plan: dict[str, Any], request: dict[str, Any] | None = None, *,
               urdf_path: Path | None = None, max_frames: int = MAX_FRAMES,
               max_rate_hz: float = MAX_FRAME_RATE_HZ) -> dict[str, Any]:
    """Everything the page draws, as a JSON-ready dict (see the module docstring for frames).

    ``urdf_path`` overrides the robot's shipped URDF (tests, a robot with other geometry).
    """
    from robots.spec import get_robot

    for key in ("times", "joints", "base", "end_effector"):
        if not plan.get(key):
            raise PlanDataError(f"the plan has no {key!r} (status {plan.get('status')!r}): "
                                "nothing to draw")
    spec = get_robot(plan["robot"])
    robot = load_robot_model(urdf_path or spec.urdf_path)
    joint_names = list(plan.get("joint_names") or spec.arm_joints)
    t_s = np.asarray(plan["times"], float)
    q_rad = plan["joints"]["positions"]
    base_poses = plan["base"]["poses"]
    picked = frame_indices(t_s, max_rate_hz, max_frames)
    shapes = _shapes(robot)
    req_traj = (request or {}).get("trajectory") or {}
    req_positions = req_traj.get("positions") if req_traj.get("times") else None
    return {
        "format": "mmplan-viewer/1",
        "robot": plan["robot"], "joint_names": joint_names, "cyclic": _is_cyclic(plan, request),
        **_header(plan),
        "limits": _limits(plan["robot"], joint_names), "tolerances": _tolerances(request),
        "bodies": [robot.model.names[i] for i in range(robot.model.njoints)],
        "geometry_source": robot.source, "shapes": shapes, "skeleton": _skeleton(robot.model),
        "tool": _tool(robot, spec.ee_frame), "footprint": _footprint(shapes),
        "frames": {"t_s": [round(float(t_s[k]), 4) for k in picked],
                   "sample": picked,
                   "body_poses": [body_poses_world(robot, joint_names, q_rad[k], base_poses[k])
                                  for k in picked]},
        "series": series(plan, request),
        "paths": {"achieved": _round(plan["end_effector"]["positions"], 4),
                  "requested": _round(req_positions, 4) if req_positions else None,
                  "requested_t_s": _round(req_traj["times"], 4) if req_positions else None,
                  "base": _round(np.asarray(base_poses, float)[:, :3], 4)},
        "obstacles": _obstacles(request),
        "clearance_margin_m": ((request or {}).get("collision") or {}).get("clearance_m"),
    }


def link_origins_world(plan: dict[str, Any], sample: int, urdf_path: Path | None = None
                       ) -> tuple[list[str], np.ndarray, list[tuple[int, int]]]:
    """The robot as a stick figure at one sample, for static pictures (the report's PNGs):
    link names, their origins in the world (n x 3, m) and the parent-child edges between them."""
    from robots.spec import get_robot

    spec = get_robot(plan["robot"])
    robot = load_robot_model(urdf_path or spec.urdf_path)
    joint_names = list(plan.get("joint_names") or spec.arm_joints)
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data,
                                _q_full(model, joint_names, plan["joints"]["positions"][sample]))
    base_w = base_placement_world(plan["base"]["poses"][sample])
    skeleton = _skeleton(model)
    names = [p["name"] for p in skeleton["points"]]
    origins = np.array([(base_w * data.oMf[model.getFrameId(n)]).translation for n in names])
    return names, origins, [tuple(e) for e in skeleton["edges"]]
