"""Seeded random end-effector trajectories for robustness tests and benchmarks.

``generate_case(seed)`` returns a :class:`Case`: a reference (time stamps, positions,
orientations), the planning options to use with it (orientation mode, cyclic, boundary, fixed
start) and what the case expects (``reachable`` or ``unreachable`` with the offending time
stamps). The same seed always gives the same case, bit for bit; ``generate_cases(n, seed)`` gives
a reproducible suite.

Families (all biased towards realistic printing and painting passes):

* ``wall_*``: a path in a vertical plane (a wall), tool horizontal and pointing into the wall
  (tilted by at most a few degrees); ellipse, closed Fourier curve, polygon, vertical raster
  strokes, open spline. Heights 0.35 .. 1.8 m.
* ``floor_*``: a path in a horizontal plane at 0.35 .. 1.2 m (a floor or a table), with a gentle
  height undulation, tool pointing down (tilted by at most 15 deg); ellipse, Fourier blob,
  polygon, raster infill, open spline.
* ``helix``: round a pillar, tool horizontal and pointing at its axis, climbing 0.4 .. 1.7 m.
* ``unreachable_*``: a reachable case with a few samples moved out of reach of every base pose
  (above the arm's reach, or below the floor), or a whole path above the reach.

Closed paths are planned cyclically or from rest to rest, open ones from rest to rest or with
free boundary velocities. Paths span 0.3 .. 6 m horizontally (so the base drives and turns),
last 5 .. 60 s and have 50 .. 3000 samples.

How reachability is ensured (the planner is not consulted; everything below is geometry):

1. Heights. The reachable tool heights depend only on the tool axis' elevation, since the base
   can stand anywhere and face any way. Sampling the UR5e's forward kinematics on the MiR100
   (shoulder at 1.0045 m) gives, for tool0: tool pointing down 0.10 .. 1.72 m, tool horizontal
   0.12 .. 1.93 m, nothing above 1.963 m. That is the envelope without collisions; kept 2 cm
   from its own body and top module the arm gets no lower than 0.331 m (tool down) and
   0.314 m (tool horizontal), so the generator keeps the tool-down families within
   0.35 .. 1.2 m and the horizontal ones within 0.35 .. 1.8 m (1.7 m if tilted downwards):
   every target at least 19 mm above the collision-aware floor and 0.13 m below the top.
2. Orientations that the joints can follow. Where the base has to turn round a closed loop, a
   world-fixed tool orientation would need a wrist turn of a whole lap, beyond the joints'
   +-pi. So on turning floor paths the full orientation's yaw follows the path tangent (a knife or
   a flat nozzle), and at polygon corners the tool stops and turns in place; wall paths keep a
   constant orientation (the base need not turn); the helix' tool turns with the pillar's
   radial direction.
3. Speeds and accelerations. The timing is a velocity profile along a combined path length
   ``d sigma^2 = ds^2 + (lambda d theta)^2`` (position and rotation): speed at most v_max (0.15 ..
   0.45 m/s of tool speed, v_max / lambda <= 0.6 rad/s of tool rotation), normal acceleration
   ``sigma_dot^2 kappa`` and tangential acceleration at most a_max (0.3 .. 0.8 m/s^2), found by the
   usual forward and backward passes; corners of polylines have unbounded curvature, so the
   tool slows almost to a stop there. Rest-to-rest paths start and end at zero speed, cyclic ones
   use a periodic profile. The fastest profile is then slowed down to the drawn duration; a path
   whose fastest profile needs more than 60 s is shrunk. The peak speed, acceleration and
   rotation rate are kept in ``Case.params``.
4. Fixed starts. A fixed start base pose is drawn near the first target (at most 0.8 m away
   horizontally) and kept only if an independent damped least-squares IK (Pinocchio, seeded
   with the robot's nominal postures) reaches the first target from it, away from the joint
   limits and with those joints clear of the robot's own body and links by the exact URDF
   shapes (coal: ``FIXED_START_CLEARANCE_M`` from the body and the floor,
   ``FIXED_START_SELF_CLEARANCE_M`` between links; more than the request's 2 cm, since the
   planner's spheres enclose the shapes); the IK's joint angles are given as the fixed start
   joints for half of those. Half of the fixed starts face across the path: their heading is
   45-180 degrees either way from the path's start tangent, so the base must turn or
   manoeuvre while the arm holds the tool; the others face any way (a horizontal tool: the
   way the nominal posture points it).

Truly unreachable samples are put at least 0.35 m above the highest reachable tool height
(above 2.3 m) or below the floor (the planner's own reach bound, shoulder height + 1.15 m =
2.154 m, is looser than the true 1.963 m; ``unreachable_band`` cases sit between the two to
probe that gap and are not part of the default suite).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, Slerp

from evaluation.clearance import ClearanceChecker
from evaluation.ik import arm_ik, pin_model
from robots.frames import matrix_to_quat_xyzw, rot_z
from robots.geometry import NEVER_IN_CONTACT
from robots.model import load_robot
from solver.problem import (
    Boundary,
    Environment,
    FixedStart,
    Obstacle,
    ObstacleShape,
    OrientationMode,
    PlanningProblem,
)

ROBOT = "ur5e_mir100"
SAMPLES_RANGE = (50, 3000)
DURATION_RANGE_S = (5.0, 60.0)
ACROSS_RANGE_M = (0.3, 6.0)
# The lowest heights sit inside the collision-aware envelope: with the planner's spheres kept
# 2 cm from the MiR and the top module, tool0 gets no lower than 0.331 m pointing down (within
# 1 deg; 0.310 m at 15 deg) and 0.314 m horizontal (+-12 deg), see ROBUSTNESS.md. From 0.35 m
# every plain target keeps >= 19 mm (tool down) and >= 36 mm (horizontal) above that floor.
COLLISION_AWARE_LOWEST_M = 0.35
WALL_HEIGHTS_M = (COLLISION_AWARE_LOWEST_M, 1.8)  # tool horizontal
WALL_HEIGHTS_TILTED_DOWN_M = (COLLISION_AWARE_LOWEST_M, 1.7)
FLOOR_HEIGHTS_M = (COLLISION_AWARE_LOWEST_M, 1.2)  # tool down
HELIX_HEIGHTS_M = (0.4, 1.7)
TRUE_REACH_TOP_M = 1.963  # highest tool0 height of any configuration (FK sampling, see above)
UNREACHABLE_ABOVE_M = 2.3
TOOL_SPEED_RANGE = (0.15, 0.45)  # m/s
TOOL_ACCEL_RANGE = (0.3, 0.8)  # m/s^2
TOOL_ROTATION_RATE_MAX = 0.6  # rad/s
DENSE_POINTS = 6000

TOOL_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
# Tool z along world +y, tool y up (the seed's rotation); Rz(a) of it points the tool at angle
# a + pi/2 in the floor plane.
TOOL_ALONG_Y = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

REACHABLE_KINDS = (
    "wall_ellipse", "wall_fourier", "wall_polygon", "wall_raster", "wall_spline",
    "floor_ellipse", "floor_fourier", "floor_polygon", "floor_raster", "floor_spline",
    "helix",
)
KIND_WEIGHTS = (1.0, 0.8, 1.0, 1.0, 1.0, 1.0, 0.8, 1.0, 1.0, 1.0, 0.6)
UNREACHABLE_KINDS = ("unreachable_above", "unreachable_below", "unreachable_ceiling")
CLOSED_KINDS = {"wall_ellipse", "wall_fourier", "wall_polygon", "floor_ellipse",
                "floor_fourier", "floor_polygon"}
CORNER_KINDS = {"wall_polygon", "wall_raster", "floor_polygon", "floor_raster"}


@dataclass
class Case:
    """One generated planning case and what it should come back as."""

    case_id: str
    seed: int
    kind: str
    closed: bool
    corners: bool
    t_s: np.ndarray
    positions_world_m: np.ndarray
    orientations_xyzw: np.ndarray | None
    orientation: OrientationMode
    cyclic: bool
    boundary: Boundary
    start: FixedStart | None = None
    expect: str = "reachable"  # or "unreachable"
    unreachable_t_s: list[float] = field(default_factory=list)
    params: dict = field(default_factory=dict)
    # The request's ``environment`` as JSON (``floor``, ``obstacles``: shape dicts in the world
    # frame); None: the planner's default (the floor, no obstacles).
    environment: dict | None = None

    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    def problem(self, **overrides: object) -> PlanningProblem:
        """The :class:`PlanningProblem` of this case (keyword arguments override options)."""
        kwargs: dict = dict(
            t_s=self.t_s, positions_world_m=self.positions_world_m,
            orientations_xyzw=self.orientations_xyzw, robot=load_robot(ROBOT),
            orientation=self.orientation, cyclic=self.cyclic, boundary=self.boundary,
            start=self.start)
        if self.environment is not None:
            kwargs["environment"] = environment_from_json(self.environment)
        kwargs.update(overrides)
        return PlanningProblem(**kwargs)

    def summary(self) -> dict:
        """The case without its arrays: what a benchmark row reports about it."""
        return {
            "case_id": self.case_id, "seed": self.seed, "kind": self.kind,
            "closed": self.closed, "corners": self.corners, "n_samples": self.n_samples,
            "duration_s": float(self.t_s[-1] - self.t_s[0]),
            "orientation": self.orientation.value, "cyclic": self.cyclic,
            "boundary": self.boundary.value, "fixed_start": self.start is not None,
            "fixed_start_joints": self.start is not None and self.start.q_rad is not None,
            "expect": self.expect, "params": self.params, "environment": self.environment,
        }

    def to_json(self) -> dict:
        out = self.summary()
        out.update(
            t_s=self.t_s.tolist(), positions_world_m=self.positions_world_m.tolist(),
            orientations_xyzw=(None if self.orientations_xyzw is None
                               else self.orientations_xyzw.tolist()),
            start=None if self.start is None else asdict(self.start),
            unreachable_t_s=self.unreachable_t_s)
        return out

    @classmethod
    def from_json(cls, d: dict) -> Case:
        start = d.get("start")
        if start is not None:
            start = FixedStart(
                base_pose_world=(None if start["base_pose_world"] is None
                                 else tuple(start["base_pose_world"])),
                q_rad=None if start["q_rad"] is None else tuple(start["q_rad"]))
        o = d.get("orientations_xyzw")
        return cls(
            case_id=d["case_id"], seed=d["seed"], kind=d["kind"], closed=d["closed"],
            corners=d["corners"], t_s=np.asarray(d["t_s"], float),
            positions_world_m=np.asarray(d["positions_world_m"], float),
            orientations_xyzw=None if o is None else np.asarray(o, float),
            orientation=OrientationMode(d["orientation"]), cyclic=d["cyclic"],
            boundary=Boundary(d["boundary"]), start=start, expect=d["expect"],
            unreachable_t_s=list(d.get("unreachable_t_s", [])), params=d.get("params", {}),
            environment=d.get("environment"))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json()))

    @classmethod
    def load(cls, path: str | Path) -> Case:
        return cls.from_json(json.loads(Path(path).read_text()))


def environment_from_json(env: dict) -> Environment:
    """The planner's :class:`Environment` of a request-style ``environment`` dict (world frame,
    metres: ``center``, box ``size`` and ``yaw``, sphere/cylinder ``radius``, ``height``)."""
    def obstacle(o: dict) -> Obstacle:
        size = o.get("size")
        return Obstacle(ObstacleShape(o["shape"]), tuple(float(v) for v in o["center"]),
                        size_m=None if size is None else tuple(float(v) for v in size),
                        yaw_rad=float(o.get("yaw", 0.0)), radius_m=o.get("radius"),
                        height_m=o.get("height"))
    return Environment(floor=bool(env.get("floor", True)),
                       obstacles=tuple(obstacle(o) for o in env.get("obstacles", ())))


# ---- geometry: dense paths of positions and rotations -------------------------------------


def _resample_polyline(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points along the polyline through ``vertices``, evenly by length, keeping corners."""
    seg = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
    counts = np.maximum(2, np.round(n * seg / max(seg.sum(), 1e-12)).astype(int))
    parts = []
    for k in range(len(seg)):
        s = np.linspace(0.0, 1.0, counts[k], endpoint=False)
        parts.append(vertices[k] + s[:, None] * (vertices[k + 1] - vertices[k]))
    parts.append(vertices[-1:])
    return np.vstack(parts)


def _fourier_curve(rng: np.random.Generator, n: int, harmonics: int = 3) -> np.ndarray:
    """A random smooth closed planar curve (n+1 points, last = first), unit-ish size."""
    u = np.linspace(0.0, 2 * np.pi, n + 1)
    xy = np.zeros((n + 1, 2))
    xy[:, 0] = np.cos(u)
    xy[:, 1] = rng.uniform(0.3, 1.0) * np.sin(u)
    for k in range(2, harmonics + 1):
        amp = rng.normal(0.0, 0.25 / k**1.5, size=4)
        xy[:, 0] += amp[0] * np.cos(k * u) + amp[1] * np.sin(k * u)
        xy[:, 1] += amp[2] * np.cos(k * u) + amp[3] * np.sin(k * u)
    xy[-1] = xy[0]
    return xy


def _polygon(rng: np.random.Generator, closed: bool = True) -> np.ndarray:
    """Vertices of a random star-shaped polygon round the origin (closed: last = first)."""
    k = int(rng.integers(3, 7))
    ang = np.sort(rng.uniform(0, 2 * np.pi, k))
    # Spread the angles a little so no two vertices nearly coincide.
    ang = 0.5 * ang + 0.5 * np.linspace(0, 2 * np.pi, k, endpoint=False) + ang[0] * 0.5
    rad = rng.uniform(0.6, 1.0, k)
    v = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    return np.vstack([v, v[:1]]) if closed else v


def _raster(rng: np.random.Generator) -> np.ndarray:
    """Boustrophedon strokes in the unit square: strokes along y, stepping along x."""
    m = int(rng.integers(2, 7))
    xs = np.linspace(0.0, 1.0, m)
    pts = []
    for i, x in enumerate(xs):
        a, b = (0.0, 1.0) if i % 2 == 0 else (1.0, 0.0)
        pts += [(x, a), (x, b)]
    return np.array(pts)


def _spline(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random smooth open planar curve heading roughly along +x, unit-ish size."""
    k = int(rng.integers(4, 7))
    x = np.linspace(0.0, 1.0, k) + rng.uniform(-0.08, 0.08, k) * np.r_[0, np.ones(k - 2), 0]
    y = rng.uniform(-0.35, 0.35, k)
    s = np.linspace(0.0, 1.0, k)
    u = np.linspace(0.0, 1.0, n + 1)
    return np.column_stack([CubicSpline(s, x)(u), CubicSpline(s, y)(u)])


def _horizontal_extent(xy: np.ndarray) -> float:
    sub = xy[:: max(1, len(xy) // 400)]
    d = sub[:, None, :] - sub[None, :, :]
    return float(np.sqrt(np.max(np.sum(d * d, axis=2))))


def _scale_to(xy: np.ndarray, size: float) -> np.ndarray:
    c = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return (xy - c) * (size / max(_horizontal_extent(xy), 1e-9))


def _fit_interval(z: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Shift (and if needed shrink) heights ``z`` into [lo, hi]."""
    span = float(z.max() - z.min())
    if span > hi - lo:
        z = (z - z.min()) * ((hi - lo) / span) + lo
    if z.min() < lo:
        z = z + (lo - z.min())
    if z.max() > hi:
        z = z - (z.max() - hi)
    return z


def _yaw_rotations(xy: np.ndarray, closed: bool) -> np.ndarray:
    """Tangent yaw per dense point (unwrapped), for tool-down paths whose yaw follows the path."""
    d = np.gradient(xy, axis=0)
    if closed:
        d[0] = d[-1] = xy[1] - xy[-2]
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def _insert_turns(P: np.ndarray, yaw: np.ndarray, corner_idx: list[int],
                  rad_per_point: float = 0.002) -> tuple[np.ndarray, np.ndarray]:
    """At each corner, stop and turn the yaw in place from the incoming to the outgoing segment."""
    Ps, Ys = [], []
    prev = 0
    for c in corner_idx:
        Ps.append(P[prev:c])
        Ys.append(yaw[prev:c])
        y_in = yaw[c - 1]
        y_out = yaw[c]
        dy = (y_out - y_in + np.pi) % (2 * np.pi) - np.pi
        n_turn = max(20, int(math.ceil(abs(dy) / rad_per_point)))
        s = np.linspace(0.0, 1.0, n_turn)
        Ps.append(np.repeat(P[c:c + 1], n_turn, axis=0))
        Ys.append(y_in + dy * s)
        # Re-base the rest so the yaw stays continuous (the shortest turn may differ by 2 pi).
        yaw = yaw.copy()
        yaw[c:] += (y_in + dy) - yaw[c]
        prev = c + 1
    Ps.append(P[prev:])
    Ys.append(yaw[prev:])
    return np.vstack(Ps), np.concatenate(Ys)


def _segment_yaw(P: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Yaw of each point's outgoing segment on a polyline resampled by _resample_polyline, and
    the indices where the direction changes (the corners)."""
    d = np.diff(P[:, :2], axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    yaw = np.append(yaw, yaw[-1])
    change = np.abs((np.diff(yaw) + np.pi) % (2 * np.pi) - np.pi) > 1e-6
    corners = [int(i) + 1 for i in np.nonzero(change)[0]]
    return yaw, corners


# ---- timing -----------------------------------------------------------------------------


def _rotvecs(R: np.ndarray) -> np.ndarray:
    """World-frame rotation vectors from each R[i] to R[i+1]."""
    rel = Rotation.from_matrix(np.einsum("nji,njk->nik", R[:-1], R[1:]))
    return np.einsum("nij,nj->ni", R[:-1], rel.as_rotvec())


def _time_law(P: np.ndarray, R: np.ndarray, v_max: float, a_max: float, lam: float,
              periodic: bool, rest: bool) -> tuple[np.ndarray, np.ndarray]:
    """Times of the dense points and path speeds there, for the fastest profile within the
    bounds (see the module doc)."""
    dp = np.diff(P, axis=0)
    dth = _rotvecs(R)
    step = np.hstack([dp, lam * dth])  # combined 6-D increments
    ds = np.linalg.norm(step, axis=1)
    ds = np.maximum(ds, 1e-9)
    tang = step / ds[:, None]
    m = len(ds)
    # Curvature at interior points: change of the unit tangent per combined length.
    if periodic:
        prev_t = np.roll(tang, 1, axis=0)
        prev_ds = np.roll(ds, 1)
        kappa_in = np.linalg.norm(tang - prev_t, axis=1) / (0.5 * (ds + prev_ds))
        kappa = np.append(kappa_in, kappa_in[0])
    else:
        k_int = np.linalg.norm(np.diff(tang, axis=0), axis=1) / (0.5 * (ds[1:] + ds[:-1]))
        kappa = np.concatenate([[k_int[0] if k_int.size else 0.0], k_int,
                                [k_int[-1] if k_int.size else 0.0]])
    vb = np.minimum(v_max, np.sqrt(a_max / np.maximum(kappa, 1e-12)))
    # A corner (the tangent turns by more than ~3 deg at one point): stop there exactly.
    vb[kappa * np.concatenate([ds[:1], 0.5 * (ds[1:] + ds[:-1]), ds[-1:]]) > 0.05] = 0.0
    if rest and not periodic:
        vb[0] = vb[-1] = 0.0
    if periodic:
        # Three laps of the passes; the middle lap is periodic to within rounding.
        vb3 = np.concatenate([vb[:-1]] * 3 + [vb[:1]])
        ds3 = np.concatenate([ds] * 3)
        v3 = _passes(vb3, ds3, a_max)
        v = v3[m:2 * m + 1]
    else:
        v = _passes(vb, ds, a_max)
    vv = v[:-1] + v[1:]
    # Constant acceleration within each dense interval; from rest to rest: accelerate, brake.
    dt = np.where(vv > 1e-9, 2.0 * ds / np.maximum(vv, 1e-12), 2.0 * np.sqrt(ds / a_max))
    return np.concatenate([[0.0], np.cumsum(dt)]), v


def _passes(vb: np.ndarray, ds: np.ndarray, a: float) -> np.ndarray:
    v = vb.copy()
    for i in range(len(ds)):
        v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2 * a * ds[i]))
    for i in range(len(ds) - 1, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * a * ds[i]))
    return v


def _sample(P: np.ndarray, R: np.ndarray, tau: np.ndarray, v: np.ndarray, t: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Positions and rotations at times ``t`` on the dense path timed by ``tau`` (speeds ``v``).

    Within a dense interval the path speed changes linearly in time (constant acceleration),
    so sampling finer than the dense points does not turn a start from rest into a step.
    """
    t = np.clip(t, tau[0], tau[-1])
    i = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, len(tau) - 2)
    dt = tau[i + 1] - tau[i]
    s = (t - tau[i]) / np.maximum(dt, 1e-15)
    v0, v1 = v[i], v[i + 1]
    vv = v0 + v1
    with np.errstate(invalid="ignore", divide="ignore"):
        f_acc = (v0 * s + 0.5 * (v1 - v0) * s * s) / np.where(vv > 1e-9, 0.5 * vv, 1.0)
    f = np.where(vv > 1e-9, f_acc, 3 * s * s - 2 * s**3)
    f = np.clip(f, 0.0, 1.0)
    pos = P[i] + f[:, None] * (P[i + 1] - P[i])
    keep = np.concatenate([[True], np.diff(tau) > 1e-12])
    virtual = tau[i] + f * dt
    rot = Slerp(tau[keep], Rotation.from_matrix(R[keep]))(
        np.clip(virtual, tau[0], tau[-1])).as_matrix()
    return pos, rot


def _peaks(t: np.ndarray, P: np.ndarray, R: np.ndarray) -> dict:
    """Peak tool speed, acceleration and rotation rate of a sampled reference."""
    h = np.diff(t)
    v = np.diff(P, axis=0) / h[:, None]
    w = np.linalg.norm(_rotvecs(R), axis=1) / h
    a = np.linalg.norm(np.diff(v, axis=0), axis=1) / (0.5 * (h[1:] + h[:-1])) if len(h) > 1 \
        else np.zeros(1)
    return {"peak_speed_m_s": round(float(np.max(np.linalg.norm(v, axis=1))), 4),
            "peak_accel_m_s2": round(float(np.max(a)), 4),
            "peak_rotation_rate_rad_s": round(float(np.max(w)), 4)}


# ---- the families -----------------------------------------------------------------------


def _tilt(rng: np.random.Generator, max_deg: float, down_max_deg: float | None = None
          ) -> tuple[np.ndarray, float]:
    """A small rotation in the tool frame (about tool x and y); returns it and the elevation."""
    ax = math.radians(rng.uniform(-max_deg, max_deg))
    lo = -max_deg if down_max_deg is None else -down_max_deg
    ay = math.radians(rng.uniform(lo, max_deg))
    return Rotation.from_euler("xy", [ax, ay]).as_matrix(), math.degrees(ax)


def _wall(kind: str, rng: np.random.Generator, across: float, n: int, closed: bool
          ) -> tuple[np.ndarray, np.ndarray, dict]:
    psi = rng.uniform(-np.pi, np.pi)  # wall direction in the floor plane
    e_h = np.array([math.cos(psi), math.sin(psi), 0.0])
    origin = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), 0.0])
    # Tool into the wall: horizontal, perpendicular to e_h. Tilt: a rotation about tool x
    # tips the tool axis up or down (tool y is up); allow at most 5 deg downwards.
    tilt, _ = _tilt(rng, 12.0)
    R0 = rot_z(psi) @ TOOL_ALONG_Y @ tilt
    elevation = math.degrees(math.asin(float(np.clip(R0[2, 2], -1, 1))))
    lo, hi = WALL_HEIGHTS_M if elevation >= -2.0 else WALL_HEIGHTS_TILTED_DOWN_M
    height = min(rng.uniform(0.2, 1.5), hi - lo)
    if kind == "wall_ellipse":
        u = np.linspace(0, 2 * np.pi, n + 1)
        ab = np.column_stack([np.cos(u), np.sin(u)])
        ab[-1] = ab[0]
    elif kind == "wall_fourier":
        ab = _fourier_curve(rng, n)
    elif kind == "wall_polygon":
        ab = _resample_polyline(_polygon(rng), n)
    elif kind == "wall_raster":
        r = _raster(rng)
        ab = _resample_polyline(r, n)
    else:  # wall_spline
        ab = _spline(rng, n)
    a = ab[:, 0]
    a = (a - 0.5 * (a.min() + a.max())) * (across / max(float(np.ptp(a)), 1e-9))
    z = ab[:, 1]
    z = (z - z.min()) * (height / max(float(np.ptp(z)), 1e-9))
    # max: hi - height can round below lo
    z = _fit_interval(z + rng.uniform(lo, max(lo, hi - height)), lo, hi)
    P = origin[None] + a[:, None] * e_h[None] + z[:, None] * np.array([0.0, 0.0, 1.0])
    R = np.repeat(R0[None], len(P), axis=0)
    return P, R, {"wall_direction_rad": round(psi, 4), "tool_elevation_deg": round(elevation, 2),
                  "height_range_m": [round(float(z.min()), 3), round(float(z.max()), 3)]}


def _planar_curve(shape: str, rng: np.random.Generator, n: int) -> np.ndarray:
    """A unit-ish planar curve of a family (ellipse, fourier, polygon, raster, spline)."""
    if shape == "ellipse":
        u = np.linspace(0, 2 * np.pi, n + 1)
        xy = np.column_stack([np.cos(u), rng.uniform(0.3, 1.0) * np.sin(u)])
        xy[-1] = xy[0]
        return xy
    if shape == "fourier":
        return _fourier_curve(rng, n)
    if shape == "polygon":
        return _resample_polyline(_polygon(rng), n)
    if shape == "raster":
        r = _raster(rng) * np.array([1.0, rng.uniform(0.3, 1.0)])
        return _resample_polyline(r[:, ::-1], n)  # strokes along x, stepping along y
    return _spline(rng, n)


def _down_rotations(P: np.ndarray, xy: np.ndarray, shape: str, closed: bool,
                    yaw_follows: bool, rng: np.random.Generator, tilt: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Tool-down rotations along P (tool z down, tilted by ``tilt``): yaw along the tangent
    where it can follow (turning in place at polygon corners, which inserts points into P),
    else a drawn constant yaw. Returns P, the rotations and whether the yaw follows."""
    follows = yaw_follows and shape != "raster"
    if yaw_follows and shape == "polygon":
        yaw, corners = _segment_yaw(P)
        if closed:
            # Close the lap: turn at the last vertex back to the first segment's yaw.
            yaw[-1] = yaw[0]
            corners = corners + [len(P) - 1]
        P, yaw = _insert_turns(P, yaw, corners)
    elif yaw_follows and shape != "raster" and np.max(np.abs(np.diff(
            _yaw_rotations(xy, closed)))) < math.radians(1.0):
        yaw = _yaw_rotations(xy, closed)
    else:  # a constant yaw (also where the path has a cusp the tool could not turn through)
        follows = False
        yaw = np.full(len(P), rng.uniform(-np.pi, np.pi))
    R = np.stack([rot_z(float(y)) @ TOOL_DOWN @ tilt for y in yaw])
    return P, R, follows


def _floor(kind: str, rng: np.random.Generator, across: float, n: int, closed: bool,
           yaw_follows: bool, heights_m: tuple[float, float] = FLOOR_HEIGHTS_M,
           tilt_max_deg: float = 15.0) -> tuple[np.ndarray, np.ndarray, dict]:
    centre = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2)])
    turn = rng.uniform(-np.pi, np.pi)
    shape = kind.split("_", 1)[1]
    xy = _planar_curve(shape, rng, n)
    xy = _scale_to(xy, across) @ rot_z(turn)[:2, :2].T + centre
    lo, hi = heights_m
    z0 = rng.uniform(lo, hi)
    amp = rng.uniform(0.0, 0.1)
    u = np.linspace(0, 2 * np.pi, len(xy))
    z = _fit_interval(z0 + amp * np.sin(int(rng.integers(1, 3)) * u + rng.uniform(0, 6.3)),
                      lo, hi)
    if closed:
        z[-1] = z[0]
    P = np.column_stack([xy, z])
    tilt, _ = _tilt(rng, tilt_max_deg)
    P, R, follows = _down_rotations(P, xy, shape, closed, yaw_follows, rng, tilt)
    return P, R, {"height_range_m": [round(float(P[:, 2].min()), 3),
                                     round(float(P[:, 2].max()), 3)],
                  "yaw_follows_path": bool(follows)}


def _helix(rng: np.random.Generator, across: float, n: int) -> tuple[np.ndarray, np.ndarray,
                                                                    dict]:
    r = 0.5 * across
    laps = rng.uniform(0.4, 1.5)
    lo, hi = HELIX_HEIGHTS_M
    z_a = rng.uniform(lo, hi - 0.2)
    z_b = rng.uniform(z_a + 0.1, hi)
    if rng.random() < 0.5:
        z_a, z_b = z_b, z_a
    centre = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2)])
    u = np.linspace(0.0, 1.0, n + 1)
    ang = rng.uniform(-np.pi, np.pi) + np.sign(rng.random() - 0.5) * 2 * np.pi * laps * u
    P = np.column_stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang),
                         z_a + (z_b - z_a) * u])
    tilt, _ = _tilt(rng, 8.0)
    # Tool z radially inwards: angle ang + pi in the floor plane.
    R = np.stack([rot_z(float(a) + np.pi / 2) @ TOOL_ALONG_Y @ tilt for a in ang])
    return P, R, {"radius_m": round(r, 3), "laps": round(laps, 3),
                  "height_range_m": [round(min(z_a, z_b), 3), round(max(z_a, z_b), 3)]}


# ---- scenes: low paths, tables, obstacles in the base's lane -------------------------------

SCENE_KINDS = ("low_ellipse", "low_fourier", "low_spline", "table_top", "table_edge",
               "lane_spline", "lane_loop")
SCENE_WEIGHTS = (0.8, 0.6, 0.8, 1.0, 0.8, 1.0, 1.0)
# Tool down, beside the MiR (body 0.352 m high). Not from 0.2 m: with the planner's spheres
# kept 2 cm from the MiR and the top module, tool0 reaches no lower than 0.331 m (tool within
# 1 deg of down), 0.317 m (10 deg), 0.310 m (15 deg): the top module stops the upper arm from
# pointing further down (SLSQP from 40 random starts over the sphere model, see ROBUSTNESS.md).
LOW_HEIGHTS_M = (COLLISION_AWARE_LOWEST_M, 0.6)
LANE_HEIGHTS_M = (COLLISION_AWARE_LOWEST_M, 1.2)
LOW_ACROSS_M = (0.8, 3.0)
LANE_LOOP_ACROSS_M = (3.0, 6.0)  # large enough for obstacles inside the loop
TABLE_LENGTH_M = (0.8, 2.0)
TABLE_DEPTH_M = (0.5, 0.8)
TABLE_HEIGHT_M = (0.4, 0.9)
TABLE_BORDER_M = 0.06  # a path on the top stays this far inside its edges
# A table_top path keeps within this distance of one long edge, the side the base works from:
# the MiR's side stays 2 cm (+ slack) off the edge, which puts the shoulder 0.32 m from it, and
# a tool-down wrist at the lowest table (0.4 m) reaches at most 0.68 m from the shoulder
# (UR5e a2 + a3 = 0.817 m, wrist 0.1 m above tool0, d4 = 0.133 m sideways): 0.32 + 0.30 m keeps
# 6 cm of that. A path across the whole top would need the base on both sides of the table.
TABLE_REACH_M = 0.30
TABLE_ASPECT_MAX = 3.0  # a table_top curve is stretched at most this much to fill its band
# tool0 above the top: wrist_1's sphere hangs ~14 mm below a level wrist (the NLP keeps 2 cm
# between it and the table), and a tilted flange dips by its radius (45 mm) x sin(tilt)
TABLE_GAP_M = (0.02, 0.05)
TABLE_TILT_MAX_DEG = 5.0
LANE_GAP_M = (0.3, 1.0)  # obstacle surface beyond the path's outermost point (half-plane)
LOOP_OBSTACLE_CLEARANCE_M = 0.35  # obstacle surface to every path point, horizontally
SCENE_CLOSED_SHAPES = {"ellipse", "fourier", "polygon"}


def _obstacle(rng: np.random.Generator) -> dict:
    """A pillar (cylinder to 2-2.5 m), a ball (sphere, 0.1-0.3 m) or a crate (box), at the
    origin of the floor plane (centre x, y = 0); the caller moves it."""
    what = str(rng.choice(["pillar", "ball", "box"]))
    if what == "pillar":
        h = rng.uniform(2.0, 2.5)
        return {"shape": "cylinder", "center": [0.0, 0.0, h / 2],
                "radius": round(rng.uniform(0.05, 0.2), 4), "height": round(h, 4)}
    if what == "ball":
        r = rng.uniform(0.1, 0.3)
        return {"shape": "sphere", "center": [0.0, 0.0, round(rng.uniform(r, 1.6), 4)],
                "radius": round(r, 4)}
    size = [round(rng.uniform(0.2, 0.8), 4), round(rng.uniform(0.2, 0.8), 4),
            round(rng.uniform(0.3, 1.0), 4)]
    return {"shape": "box", "center": [0.0, 0.0, size[2] / 2], "size": size,
            "yaw": round(rng.uniform(-np.pi, np.pi), 4)}


def _footprint_half_extent(o: dict, direction_rad: float) -> float:
    """Half the obstacle's width (m) along a floor direction at angle ``direction_rad``."""
    if o["shape"] != "box":
        return float(o["radius"])
    a = float(o["yaw"]) - direction_rad
    return abs(math.cos(a)) * o["size"][0] / 2 + abs(math.sin(a)) * o["size"][1] / 2


def _footprint_distance(o: dict, xy: np.ndarray) -> np.ndarray:
    """Horizontal distances (K,) from floor points (K, 2) to the obstacle's footprint."""
    d = xy - np.asarray(o["center"][:2])
    if o["shape"] != "box":
        return np.maximum(np.linalg.norm(d, axis=1) - float(o["radius"]), 0.0)
    c, s = math.cos(o["yaw"]), math.sin(o["yaw"])
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    excess = np.maximum(np.abs(local) - 0.5 * np.asarray(o["size"][:2]), 0.0)
    return np.linalg.norm(excess, axis=1)


def _inside_loop(xy_loop: np.ndarray, point: np.ndarray) -> bool:
    """Whether a floor point lies inside the closed polyline (even-odd ray casting)."""
    a, b = xy_loop[:-1], xy_loop[1:]
    crosses = (a[:, 1] > point[1]) != (b[:, 1] > point[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (point[1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(crosses & (x_at > point[0])) % 2)


def _moved(o: dict, xy: np.ndarray) -> dict:
    return dict(o, center=[round(float(xy[0]), 4), round(float(xy[1]), 4), o["center"][2]])


def _lane_obstacles(rng: np.random.Generator, xy_local: np.ndarray, turn: float,
                    centre: np.ndarray) -> tuple[list[dict], int]:
    """1-4 obstacles beside an open path, all in the half-plane beyond the path's outermost
    point on one side (side = +-1 in the path's frame, x along the path); the other side's
    half-plane stays free. Returns world-frame obstacles and the side."""
    side = 1 if rng.random() < 0.5 else -1
    y_out = float(np.max(side * xy_local[:, 1]))
    x_lo, x_hi = float(xy_local[:, 0].min()) - 0.3, float(xy_local[:, 0].max()) + 0.3
    out = []
    for _ in range(int(rng.integers(1, 5))):
        o = _obstacle(rng)
        lateral = y_out + rng.uniform(*LANE_GAP_M) + _footprint_half_extent(
            o, turn + side * np.pi / 2)
        local = np.array([rng.uniform(x_lo, x_hi), side * lateral])
        out.append(_moved(o, rot_z(turn)[:2, :2] @ local + centre))
    return out, side


def _loop_obstacles(rng: np.random.Generator, xy: np.ndarray, tries: int = 200) -> list[dict]:
    """1-3 obstacles inside a closed path (world frame), each footprint at least
    LOOP_OBSTACLE_CLEARANCE_M from every path point; outside the loop stays free."""
    want = int(rng.integers(1, 4))
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    sub = xy[:: max(1, len(xy) // 600)]
    out: list[dict] = []
    for _ in range(tries):
        if len(out) == want:
            break
        o = _moved(_obstacle(rng), rng.uniform(lo, hi))
        if _inside_loop(xy, np.asarray(o["center"][:2])) and float(
                _footprint_distance(o, sub).min()) >= LOOP_OBSTACLE_CLEARANCE_M:
            out.append(o)
    return out


def _low_or_lane(kind: str, shape: str, rng: np.random.Generator, across: float, n: int,
                 closed: bool, yaw_follows: bool) -> tuple[np.ndarray, np.ndarray, dict, dict]:
    """Tool-down paths low beside the robot (``low_*``) or at any tool-down height with
    obstacles where the base would drive (``lane_*``)."""
    heights = LOW_HEIGHTS_M
    if kind.startswith("lane") and rng.random() < 0.5:
        heights = LANE_HEIGHTS_M
    centre = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2)])
    turn = rng.uniform(-np.pi, np.pi)
    xy_local = _scale_to(_planar_curve(shape, rng, n), across)
    xy = xy_local @ rot_z(turn)[:2, :2].T + centre
    u = np.linspace(0, 2 * np.pi, len(xy))
    z = _fit_interval(rng.uniform(*heights) + rng.uniform(0.0, 0.05)
                      * np.sin(u + rng.uniform(0, 6.3)), *heights)
    if closed:
        z[-1] = z[0]
    P = np.column_stack([xy, z])
    tilt, _ = _tilt(rng, 10.0)
    P, R, follows = _down_rotations(P, xy, shape, closed, yaw_follows, rng, tilt)
    extra: dict = {"shape": shape, "height_range_m": [round(float(z.min()), 3),
                                                      round(float(z.max()), 3)],
                   "yaw_follows_path": bool(follows)}
    obstacles: list[dict] = []
    if kind == "lane_spline":
        obstacles, extra["obstacle_side"] = _lane_obstacles(rng, xy_local, turn, centre)
    elif kind == "lane_loop":
        obstacles = _loop_obstacles(rng, xy)
    return P, R, extra, {"floor": True, "obstacles": obstacles}


def _table(kind: str, shape: str, rng: np.random.Generator, scale: float, n: int,
           closed: bool, yaw_follows: bool) -> tuple[np.ndarray, np.ndarray, dict, dict]:
    """A box table and a tool-down path just above its top: inside the top within
    ``TABLE_REACH_M`` of one long edge (``table_top``) or along a long edge, up to 6 cm inside
    or 3 cm outside it (``table_edge``); ``working_edge`` (+-1, the table's local y) names it."""
    length, depth = rng.uniform(*TABLE_LENGTH_M), rng.uniform(*TABLE_DEPTH_M)
    height = rng.uniform(*TABLE_HEIGHT_M)
    yaw = rng.uniform(-np.pi, np.pi)
    centre = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2)])
    inner = np.array([length, depth]) - 2 * TABLE_BORDER_M
    side = 1.0 if rng.random() < 0.5 else -1.0  # the long edge the base works from
    if kind == "table_top":
        xy = _planar_curve(shape, rng, n)
        xy = xy - 0.5 * (xy.min(axis=0) + xy.max(axis=0))
        band = np.array([inner[0], TABLE_REACH_M - TABLE_BORDER_M])
        k = scale * band / np.maximum(np.ptp(xy, axis=0), 1e-9)
        k = np.minimum(k, TABLE_ASPECT_MAX * k[::-1])
        xy = xy * k + np.array([0.0, side * (depth / 2 - TABLE_BORDER_M - band[1] / 2)])
    else:
        sp = _spline(rng, n)
        edge = depth / 2 + rng.uniform(-0.06, 0.03)
        xy = np.column_stack([(sp[:, 0] - 0.5) * inner[0] * scale,
                              side * (edge + 0.1 * sp[:, 1])])
    xy = xy @ rot_z(yaw)[:2, :2].T + centre
    tilt, _ = _tilt(rng, TABLE_TILT_MAX_DEG)
    tilt_rad = math.acos(float(np.clip(tilt[2, 2], -1.0, 1.0)))
    gap = rng.uniform(*TABLE_GAP_M) + 0.1 * math.sin(tilt_rad)
    P = np.column_stack([xy, np.full(len(xy), height + gap)])
    P, R, follows = _down_rotations(P, xy, shape, closed, yaw_follows, rng, tilt)
    table = {"shape": "box", "center": [round(float(centre[0]), 4), round(float(centre[1]), 4),
                                        round(height / 2, 4)],
             "size": [round(length, 4), round(depth, 4), round(height, 4)],
             "yaw": round(yaw, 4)}
    P[:, 2] = np.round(height, 4) + gap  # on the table as rounded in the request
    extra = {"shape": shape, "table_gap_m": round(gap, 4), "yaw_follows_path": bool(follows),
             "working_edge": int(side),
             "height_range_m": [round(float(P[:, 2].min()), 3), round(float(P[:, 2].max()), 3)]}
    return P, R, extra, {"floor": True, "obstacles": [table]}


def _scene_shape(kind: str, rng: np.random.Generator) -> str:
    if kind in ("low_ellipse", "low_fourier"):
        return kind.split("_")[1]
    if kind in ("low_spline", "lane_spline"):
        return "spline"
    if kind == "lane_loop":
        return str(rng.choice(["ellipse", "fourier"]))
    if kind == "table_top":
        return str(rng.choice(["ellipse", "fourier", "polygon", "raster", "spline"]))
    return "edge"


def _scene_case(seed: int, kind: str, rng: np.random.Generator, n_samples: int | None,
                duration_s: float | None, orientation: OrientationMode | str | None,
                case_id: str | None) -> Case:
    """A case of a scene kind (see ``SCENE_KINDS`` and the module doc), no fixed start."""
    n = int(n_samples) if n_samples is not None else int(round(_log_uniform(rng, *SAMPLES_RANGE)))
    modes = ["full", "tool_axis"] if kind.startswith("table") else ["full", "tool_axis", "free"]
    mode = OrientationMode(orientation if orientation is not None else str(rng.choice(modes)))
    shape = _scene_shape(kind, rng)
    closed = shape in SCENE_CLOSED_SHAPES
    across = _log_uniform(rng, *(LANE_LOOP_ACROSS_M if kind == "lane_loop" else LOW_ACROSS_M))
    v_max = rng.uniform(*TOOL_SPEED_RANGE)
    a_max = rng.uniform(*TOOL_ACCEL_RANGE)
    is_cyclic = closed and bool(rng.random() < 0.8)
    boundary = Boundary.REST if closed or rng.random() < 0.8 else Boundary.FREE
    t_target = rng.uniform(*DURATION_RANGE_S) if duration_s is None else float(duration_s)
    geo_seed = int(rng.integers(2**31))
    built: dict = {}

    def make(size: float) -> tuple[np.ndarray, np.ndarray, dict]:
        grng = np.random.default_rng(geo_seed)
        build = _table if kind.startswith("table") else _low_or_lane
        # a table's size is drawn; its path shrinks by size / across when too long
        arg = size / across if kind.startswith("table") else size
        # A base working from one side of a table cannot wind round a closed path, and a
        # full-orientation yaw that follows the loop would need a whole lap of the wrist: on a
        # table only an open path's yaw follows it.
        follows = mode is OrientationMode.FULL and not (kind.startswith("table") and closed)
        P, R, extra, built["env"] = build(kind, shape, grng, arg, DENSE_POINTS, closed, follows)
        return P, R, extra

    t, pos, rot, extra = _timed_samples(make, across, v_max, a_max, v_max / TOOL_ROTATION_RATE_MAX,
                                        closed, is_cyclic, boundary, t_target, n)
    params: dict = {"v_max_m_s": round(v_max, 4), "a_max_m_s2": round(a_max, 4), **extra,
                    **_peaks(t, pos, rot), "across_m": round(_horizontal_extent(pos[:, :2]), 3),
                    "obstacles": len(built["env"]["obstacles"])}
    oris = matrix_to_quat_xyzw(rot)
    if mode is OrientationMode.FREE and rng.random() < 0.5:
        oris = None
    return Case(case_id=case_id or f"{kind}-{seed}", seed=int(seed), kind=kind, closed=closed,
                corners=shape in ("polygon", "raster"), t_s=t, positions_world_m=pos,
                orientations_xyzw=oris, orientation=mode, cyclic=is_cyclic, boundary=boundary,
                params=params, environment=built["env"])


# ---- fixed starts: an independent IK ------------------------------------------------------

# A fixed start's joints keep this far from the base's body and the floor (m) and between arm
# links (m), by the URDF's exact shapes: the request's 2 cm plus 3 cm, because the planner's
# spheres enclose those shapes (one with 1 cm from the shapes can already overlap its spheres).
FIXED_START_CLEARANCE_M = 0.05
FIXED_START_SELF_CLEARANCE_M = 0.03
# Of the fixed starts, the share whose heading is across the path (see ``_fixed_start``).
FIXED_START_ACROSS = 0.5


@cache
def _start_checker(robot: str) -> ClearanceChecker:
    """One exact checker (coal on the URDF's collision shapes, no obstacles) per robot."""
    return ClearanceChecker(robot)


def start_clear(robot: str, base_pose_world: np.ndarray, q_rad: np.ndarray) -> bool:
    """Whether the robot at one base pose (x, y, phi in the world; m, rad) and joints (rad)
    keeps ``FIXED_START_CLEARANCE_M`` from its body and the floor and
    ``FIXED_START_SELF_CLEARANCE_M`` between its links (exact shapes, see above); link pairs
    that sit millimetres apart by construction (``robots.geometry.NEVER_IN_CONTACT``: wrist_1
    and wrist_3, the arm's base and upper arm) need only not touch."""
    checker = _start_checker(robot)
    res = checker.check_states(
        np.zeros(1), np.asarray(q_rad, float)[None], np.asarray(base_pose_world, float)[None],
        clearance_m=FIXED_START_CLEARANCE_M, self_clearance_m=FIXED_START_SELF_CLEARANCE_M)
    link = {p.name: p.link for p in checker.robot_parts}
    close_by_design = NEVER_IN_CONTACT.get(robot.split("_")[0], frozenset())
    return not any(
        v.min_distance_m < 0.0 or v.kind != "self"
        or frozenset((link.get(v.a, v.a), link.get(v.b, v.b))) not in close_by_design
        for v in res.violations)


# The fixed starts' IK seeds besides the nominal posture: the planner's own seeds when the
# suite was drawn, kept here so that the tasks stay the same when the planner's seeds change.
_START_IK_SEEDS_RAD = ((1.5, -1.6, 0.3, 0.3, 0.3, 0.0), (1.5, -1.6, 0.3, 0.3, -0.3, 0.0))


def _fixed_start(rng: np.random.Generator, robot: str, p0: np.ndarray, R0: np.ndarray,
                 mode: OrientationMode, tangent_rad: float, tries: int = 40
                 ) -> tuple[FixedStart | None, dict]:
    """A start base pose near the first target (and joints reaching it for half of them) whose
    IK posture is inside the joint limits and clear of the robot itself; None if none is found
    in ``tries`` draws, with the reason in the returned params. For FIXED_START_ACROSS of them
    the heading is across the path: 45-180 degrees either way from its start tangent
    (``tangent_rad``), so the base must turn or manoeuvre while the arm holds the tool."""
    across = bool(rng.random() < FIXED_START_ACROSS)
    model, data, fid, spec = pin_model(robot)
    seeds = [np.array(spec.q_nominal_rad)] + [np.array(s) for s in _START_IK_SEEDS_RAD]
    q_nom = np.array(spec.q_nominal_rad)
    pin.framesForwardKinematics(model, data, q_nom)
    reach_xy = data.oMf[fid].translation[:2].copy()  # where the nominal posture holds the tool
    margin = 0.3
    lo = np.array(spec.limits.q_min_rad) + margin
    hi = np.array(spec.limits.q_max_rad) - margin
    in_collision = 0
    for _ in range(tries):
        phi = rng.uniform(-np.pi, np.pi)
        if across:
            phi = tangent_rad + rng.choice([-1.0, 1.0]) * rng.uniform(np.pi / 4, np.pi)
        elif mode is not OrientationMode.FREE and abs(R0[2, 2]) < 0.9:
            # A horizontal tool: face the base so the nominal posture points the tool its way.
            tool_yaw = math.atan2(R0[1, 2], R0[0, 2])
            phi = tool_yaw - math.pi / 2 + rng.normal(0.0, 0.3)
        xy = p0[:2] - rot_z(phi)[:2, :2] @ reach_xy + rng.normal(0.0, 0.15, 2)
        if np.linalg.norm(xy - p0[:2]) > 0.8:
            continue
        base = np.array([xy[0], xy[1], phi])
        for seed in seeds:
            q, pe, ang = arm_ik(robot, base, p0, R0, mode, seed)
            if not (pe < 1e-5 and ang < 0.01 and np.all(q > lo) and np.all(q < hi)):
                continue
            if not start_clear(robot, base, q):
                in_collision += 1  # a posture folded into itself or into the base
                continue
            with_q = bool(rng.random() < 0.5)
            start = FixedStart(base_pose_world=tuple(float(v) for v in base),
                               q_rad=tuple(float(v) for v in q) if with_q else None)
            rel = math.remainder(phi - tangent_rad, 2 * math.pi)
            return start, {"fixed_start_distance_m": round(
                float(np.linalg.norm(xy - p0[:2])), 3), "fixed_start_across": across,
                "fixed_start_heading_to_path_deg": round(math.degrees(rel), 1)}
    why = "no IK solution found"
    if in_collision:
        why = f"no IK solution clear of the robot itself ({in_collision} in collision)"
    return None, {"fixed_start": f"{why}; planned without a fixed start"}


def _start_tangent(pos: np.ndarray) -> float:
    """Heading (rad) of the path's floor-plane direction at its start: towards the first
    point 5 cm or more away (a path may start at rest, or straight up)."""
    d = np.linalg.norm(pos[:, :2] - pos[0, :2], axis=1)
    k = int(np.argmax(d >= 0.05)) if np.any(d >= 0.05) else len(pos) - 1
    v = pos[k, :2] - pos[0, :2]
    return float(math.atan2(v[1], v[0]))


# ---- the generator ----------------------------------------------------------------------


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _timed_samples(make: Callable[[float], tuple[np.ndarray, np.ndarray, dict]],
                   across: float, v_max: float, a_max: float, lam: float, closed: bool,
                   is_cyclic: bool, boundary: Boundary, t_target_s: float, n: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Times (n,), positions (n, 3) and rotations (n, 3, 3) of the dense path ``make(across)``
    timed by the velocity profile and slowed to ``t_target_s`` (clipped to the duration range);
    a path whose fastest profile needs more than 60 s is made again smaller."""
    for _ in range(20):
        P, R, extra = make(across)
        tau, v_path = _time_law(P, R, v_max, a_max, lam, periodic=closed and is_cyclic,
                                rest=boundary is Boundary.REST)
        if tau[-1] <= DURATION_RANGE_S[1]:
            break
        across *= 0.8 * DURATION_RANGE_S[1] / tau[-1]  # too long to run in 60 s: shrink
    T = float(np.clip(t_target_s, max(tau[-1], DURATION_RANGE_S[0]), DURATION_RANGE_S[1]))
    t = np.linspace(0.0, T, n)
    pos, rot = _sample(P, R, tau, v_path, t * (tau[-1] / T))
    if closed:
        pos[-1] = pos[0]
        rot[-1] = rot[0]
    return t, pos, rot, extra


def generate_case(seed: int, *, kind: str | None = None, n_samples: int | None = None,
                  duration_s: float | None = None, across_m: float | None = None,
                  orientation: OrientationMode | str | None = None,
                  fixed_start: bool | None = None, cyclic: bool | None = None,
                  case_id: str | None = None, scene: bool = False) -> Case:
    """One random case, a pure function of ``seed`` and the given overrides.

    ``kind``: one of ``REACHABLE_KINDS``, ``SCENE_KINDS``, ``UNREACHABLE_KINDS`` or
    ``"unreachable_band"`` (None: a reachable kind drawn by ``KIND_WEIGHTS``, or with ``scene``
    a scene kind by ``SCENE_WEIGHTS``). Other arguments pin what would be drawn (a scene case
    takes ``n_samples``, ``duration_s`` and ``orientation``; it never has a fixed start).
    """
    rng = np.random.default_rng([int(seed), 7_531])
    if kind is None:
        kinds, weights = (SCENE_KINDS, SCENE_WEIGHTS) if scene else (REACHABLE_KINDS,
                                                                     KIND_WEIGHTS)
        w = np.asarray(weights) / np.sum(weights)
        kind = str(rng.choice(kinds, p=w))
    if kind in SCENE_KINDS:
        return _scene_case(seed, kind, rng, n_samples, duration_s, orientation, case_id)
    if kind.startswith("unreachable"):
        return _unreachable_case(seed, kind, rng, n_samples, duration_s, case_id)
    if kind not in REACHABLE_KINDS:
        raise ValueError(f"unknown kind {kind!r}")
    n = int(n_samples) if n_samples is not None else int(round(_log_uniform(rng, *SAMPLES_RANGE)))
    mode = OrientationMode(orientation) if orientation is not None else OrientationMode(
        str(rng.choice(["full", "tool_axis", "free"])))
    closed = kind in CLOSED_KINDS
    across = float(across_m) if across_m is not None else _log_uniform(rng, *ACROSS_RANGE_M)
    if kind == "helix":
        across = min(across, 3.0)
    v_max = rng.uniform(*TOOL_SPEED_RANGE)
    a_max = rng.uniform(*TOOL_ACCEL_RANGE)
    lam = v_max / TOOL_ROTATION_RATE_MAX
    if closed:
        is_cyclic = bool(rng.random() < 0.8) if cyclic is None else bool(cyclic)
        boundary = Boundary.REST
    else:
        is_cyclic = False
        boundary = Boundary.REST if rng.random() < 0.8 else Boundary.FREE
    want_start = bool(rng.random() < 0.3) if fixed_start is None else bool(fixed_start)
    t_target = rng.uniform(*DURATION_RANGE_S) if duration_s is None else float(duration_s)
    geo_seed = int(rng.integers(2**31))
    params: dict = {"v_max_m_s": round(v_max, 4), "a_max_m_s2": round(a_max, 4)}
    def make(across: float) -> tuple[np.ndarray, np.ndarray, dict]:
        grng = np.random.default_rng(geo_seed)
        if kind.startswith("wall"):
            return _wall(kind, grng, across, DENSE_POINTS, closed)
        if kind.startswith("floor"):
            return _floor(kind, grng, across, DENSE_POINTS, closed,
                          yaw_follows=mode is OrientationMode.FULL)
        return _helix(grng, across, DENSE_POINTS)

    t, pos, rot, extra = _timed_samples(make, across, v_max, a_max, lam, closed, is_cyclic,
                                        boundary, t_target, n)
    params.update(extra)
    params.update(_peaks(t, pos, rot))
    params["across_m"] = round(_horizontal_extent(pos[:, :2]), 3)
    quats = matrix_to_quat_xyzw(rot)
    start = None
    if want_start:
        start, info = _fixed_start(rng, ROBOT, pos[0], rot[0], mode, _start_tangent(pos))
        params.update(info)
    oris = quats
    if mode is OrientationMode.FREE and rng.random() < 0.5:
        oris = None  # position only, no orientations sent at all
    return Case(case_id=case_id or f"{kind}-{seed}", seed=int(seed), kind=kind, closed=closed,
                corners=kind in CORNER_KINDS, t_s=t, positions_world_m=pos,
                orientations_xyzw=oris, orientation=mode, cyclic=is_cyclic, boundary=boundary,
                start=start, params=params)


def _unreachable_case(seed: int, kind: str, rng: np.random.Generator, n_samples: int | None,
                      duration_s: float | None, case_id: str | None) -> Case:
    base = generate_case(int(rng.integers(2**31)), n_samples=n_samples, duration_s=duration_s,
                         fixed_start=False)
    p = base.positions_world_m.copy()
    n = len(p)
    if kind == "unreachable_ceiling":
        bad = np.ones(n, dtype=bool)
        p[:, 2] += UNREACHABLE_ABOVE_M + rng.uniform(0.0, 1.0) - p[:, 2].min()
    else:
        width = int(rng.integers(1, max(2, n // 10) + 1))
        k0 = int(rng.integers(1, max(2, n - width - 1)))
        bad = np.zeros(n, dtype=bool)
        bad[k0:k0 + width] = True
        if kind == "unreachable_above":
            p[bad, 2] = UNREACHABLE_ABOVE_M + rng.uniform(0.0, 1.5)
        elif kind == "unreachable_below":
            p[bad, 2] = -rng.uniform(0.4, 1.0)
        elif kind == "unreachable_band":
            p[bad, 2] = rng.uniform(TRUE_REACH_TOP_M + 0.04, 2.14)
        else:
            raise ValueError(f"unknown kind {kind!r}")
    if base.cyclic:
        p[-1] = p[0]
    params = dict(base.params, base_kind=base.kind, offending_samples=int(bad.sum()))
    return Case(case_id=case_id or f"{kind}-{seed}", seed=int(seed), kind=kind,
                closed=base.closed, corners=base.corners, t_s=base.t_s, positions_world_m=p,
                orientations_xyzw=base.orientations_xyzw, orientation=base.orientation,
                cyclic=base.cyclic, boundary=base.boundary, start=None, expect="unreachable",
                unreachable_t_s=[float(x) for x in base.t_s[bad]], params=params)


def generate_cases(n: int, seed: int = 0, unreachable_fraction: float = 0.05,
                   scene_fraction: float = 0.5) -> list[Case]:
    """A reproducible suite: ``n`` cases, about ``unreachable_fraction`` of them unreachable
    and ``scene_fraction`` of the others scene cases (low, tables, obstacles: at 0.5 indices
    2, 3, 6, 7, ...). The plain cases keep their index, seed and content at any ``scene_fraction``
    (``scene_fraction=0`` is the suite before scenes, case for case)."""
    n_bad = int(round(n * unreachable_fraction))
    bad_at = set(np.linspace(0, n - 1, n_bad + 2).round().astype(int)[1:-1]) if n_bad else set()
    cases = []
    for i in range(n):
        case_seed = seed * 1_000_003 + i
        if i in bad_at:
            kind = UNREACHABLE_KINDS[len([j for j in bad_at if j < i]) % len(UNREACHABLE_KINDS)]
            cases.append(generate_case(case_seed, kind=kind, case_id=f"{i:03d}-{kind}"))
        else:
            # by pairs of indices, so both shards of a two-way split (index % 2) get scenes
            pair = i // 2
            scene = math.floor((pair + 1) * scene_fraction) > math.floor(pair * scene_fraction)
            c = generate_case(case_seed, scene=scene)
            c.case_id = f"{i:03d}-{c.kind}"
            cases.append(c)
    return cases
