"""The independent exact clearance check of a plan: coal distances between the URDF's shapes.

It shares no code with the planner (neither ``robots.geometry`` nor ``robots.kinematics`` nor
``solver``): it reads the URDF's collision shapes with Pinocchio (``buildModelsFromUrdf``), poses
them with its own batched forward kinematics over Pinocchio's joint placements, and measures
signed distances (negative: penetration depth) with coal between

- ``self``: arm links against arm links (``base_link``'s arm base counts as arm), except links
  fixed to each other (one rigid body) and rigid bodies joined by a joint (adjacent);
- ``body``: arm links against the base's own shapes (MiR body, top module), the shoulder (adjacent
  to the base) excepted;
- ``floor``: every arm link against the floor z = 0 (the lowest point of a cylinder or box, in
  closed form, which is exact);
- ``obstacle``: every link and the base's shapes against the request's obstacles (world frame:
  ``box`` with centre, size and yaw about z; ``sphere`` with centre and radius; upright
  ``cylinder`` with centre (its middle), radius and height).

Along a plan (the service's JSON) it evaluates at ``rate_hz`` (1 kHz) and at every sample: joints
by the cubic Hermite through positions and velocities, the base by the exact unicycle arc of the
command held over each interval, started from that interval's returned pose. Exact distances are
computed only where a cheap lower bound (the distance between the shapes' bounding spheres) does
not already prove a pair farther than both its threshold and its smallest distance found so far,
so per-pair minima and every violation are exact.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from robots.spec import get_robot


@dataclass(frozen=True)
class Violation:
    """A stretch of time in which pair (a, b) stays closer than its threshold (m, s)."""

    a: str
    b: str
    kind: str
    threshold_m: float
    t_start_s: float
    t_end_s: float
    min_distance_m: float
    t_min_s: float


@dataclass(frozen=True)
class ClearanceResult:
    """Smallest signed distance over the checked times, its pair and time; per-pair minima
    (distance m, time s); the violations of the thresholds asked for."""

    min_clearance_m: float
    pair: tuple[str, str]
    t_s: float
    pair_minima: dict[tuple[str, str], tuple[float, float]]
    violations: tuple[Violation, ...]
    n_times: int
    elapsed_s: float
    kinds: dict[tuple[str, str], str] = field(repr=False, default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.violations

    def by_kind(self) -> dict[str, tuple[float, tuple[str, str], float]]:
        """Per kind (self, body, floor, obstacle): smallest distance, its pair and time. The
        overall minimum is often a designed gap between two wrist housings (millimetres)."""
        out: dict[str, tuple[float, tuple[str, str], float]] = {}
        for pair, (d, t) in self.pair_minima.items():
            kind = self.kinds.get(pair, "")
            if kind not in out or d < out[kind][0]:
                out[kind] = (d, pair, t)
        return out

    def minimum(self, a: str, b: str) -> tuple[float, float]:
        """(distance m, time s) of pair (a, b), in either order."""
        return self.pair_minima.get((a, b)) or self.pair_minima[(b, a)]

    def as_dict(self) -> dict:
        return {"min_clearance_m": self.min_clearance_m, "pair": list(self.pair),
                "t_s": self.t_s, "n_times": self.n_times, "elapsed_s": self.elapsed_s,
                "by_kind": {k: {"distance_m": d, "pair": list(p), "t_s": t}
                            for k, (d, p, t) in self.by_kind().items()},
                "pair_minima": [{"a": a, "b": b, "kind": self.kinds.get((a, b), ""),
                                 "distance_m": d, "t_s": t}
                                for (a, b), (d, t) in sorted(self.pair_minima.items())],
                "violations": [v.__dict__ for v in self.violations]}


@dataclass
class _Part:
    """One collision shape: its coal geometry, bounding radius about its centre, and where it
    sits (a Pinocchio joint and placement for robot shapes; a fixed world pose for obstacles)."""

    name: str
    link: str
    geometry: coal.CollisionGeometry
    bound_m: float
    joint: int = 0
    placement: np.ndarray = field(default_factory=lambda: np.eye(4))
    world: bool = False


def _rot_z(phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    R = np.zeros((*np.shape(phi), 3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def _bound(geom: coal.CollisionGeometry) -> float:
    if isinstance(geom, coal.Sphere):
        return float(geom.radius)
    if isinstance(geom, coal.Cylinder):
        return float(math.hypot(geom.radius, geom.halfLength))
    if isinstance(geom, coal.Box):
        return float(np.linalg.norm(geom.halfSide))
    raise ValueError(f"unsupported shape {type(geom).__name__}")


def _finite(value: object, what: str, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if (n is not None and arr.size != n) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: expected {n or 'some'} finite numbers, got {value!r}")
    return arr


def obstacle_part(index: int, obstacle: dict) -> _Part:
    """A request obstacle as a world-fixed coal shape named ``obstacle[index]``."""
    shape = obstacle.get("shape")
    centre = _finite(obstacle.get("center"), f"obstacle {index} center", 3)
    T = np.eye(4)
    T[:3, 3] = centre
    if shape == "box":
        size = _finite(obstacle.get("size"), f"obstacle {index} size", 3)
        geom: coal.CollisionGeometry = coal.Box(*size)
        T[:3, :3] = _rot_z(np.asarray(float(obstacle.get("yaw", 0.0))))
    elif shape == "sphere":
        geom = coal.Sphere(float(obstacle["radius"]))
    elif shape == "cylinder":
        geom = coal.Cylinder(float(obstacle["radius"]), float(obstacle["height"]))
    else:
        raise ValueError(f"obstacle {index}: unknown shape {shape!r}")
    return _Part(f"obstacle[{index}]", f"obstacle[{index}]", geom, _bound(geom), placement=T,
                 world=True)


class ClearanceChecker:
    """Exact distances between one robot's URDF shapes, its base, the floor and obstacles."""

    def __init__(self, robot: str, obstacles: Sequence[dict] = (), floor: bool = True,
                 self_collision: bool = True) -> None:
        spec = get_robot(robot)
        self.model, collision, _ = pin.buildModelsFromUrdf(str(spec.urdf_path))
        root = ET.parse(spec.urdf_path).getroot()
        names = _collision_names(root)
        body_of, adjacent = _bodies(root)
        base = body_of[root.find("link").attrib["name"]]  # type: ignore[union-attr]
        self.tool_body = body_of[spec.ee_frame]
        self.robot_parts = [
            _Part(names.get(o.name, o.name), self.model.frames[o.parentFrame].name, o.geometry,
                  _bound(o.geometry), o.parentJoint, o.placement.homogeneous)
            for o in collision.geometryObjects]
        self.obstacles = [obstacle_part(i, o) for i, o in enumerate(obstacles)]
        self.floor = floor
        self.pairs: list[tuple[int, int, str]] = []  # robot part indices (b < 0: obstacle -b-1)
        for i, a in enumerate(self.robot_parts):
            for j in range(i + 1, len(self.robot_parts)):
                b = self.robot_parts[j]
                ba, bb = body_of[a.link], body_of[b.link]
                if ba == bb or frozenset((ba, bb)) in adjacent:
                    continue
                # the base's own shapes (not the arm's base on base_link) against the arm: body
                if (ba == base and a.link != "base_link") or (bb == base and b.link != "base_link"):
                    self.pairs.append((i, j, "body"))
                elif self_collision:
                    self.pairs.append((i, j, "self"))
            for k in range(len(self.obstacles)):
                self.pairs.append((i, -k - 1, "obstacle"))
        self._base = base
        self._body_of = body_of

    def is_tool(self, part: _Part) -> bool:
        return self._body_of.get(part.link) == self.tool_body

    # --- poses --------------------------------------------------------------------------

    def joint_poses(self, q_rad: np.ndarray) -> list[np.ndarray]:
        """(T, 4, 4) pose of every Pinocchio joint frame in the base frame, for q (T, nq)."""
        n = q_rad.shape[0]
        poses = [np.broadcast_to(np.eye(4), (n, 4, 4))]
        for j in range(1, self.model.njoints):
            kind = self.model.joints[j].shortname()
            axis = "XYZ".index(kind[-1]) if kind[-2:] in ("RX", "RY", "RZ") else None
            if axis is None:
                raise ValueError(f"unsupported joint {kind}")
            angle = q_rad[:, self.model.joints[j].idx_q]
            c, s = np.cos(angle), np.sin(angle)
            u, w = [a for a in range(3) if a != axis]
            R = np.zeros((n, 4, 4))
            R[:, axis, axis] = R[:, 3, 3] = 1.0
            R[:, u, u], R[:, u, w], R[:, w, u], R[:, w, w] = c, -s, s, c
            poses.append(poses[self.model.parents[j]] @ self.model.jointPlacements[j].homogeneous
                         @ R)
        return poses

    def part_poses(self, q_rad: np.ndarray, base_pose_world: np.ndarray) -> list[np.ndarray]:
        """(T, 4, 4) world pose of every robot part, then of every obstacle."""
        joints = self.joint_poses(q_rad)
        B = np.zeros((q_rad.shape[0], 4, 4))
        B[:, :3, :3] = _rot_z(base_pose_world[:, 2])
        B[:, 0, 3], B[:, 1, 3], B[:, 3, 3] = base_pose_world[:, 0], base_pose_world[:, 1], 1.0
        out = [B @ joints[p.joint] @ p.placement for p in self.robot_parts]
        return out + [np.broadcast_to(p.placement, (q_rad.shape[0], 4, 4))
                      for p in self.obstacles]

    # --- distances ----------------------------------------------------------------------

    def _floor_distance(self, part: _Part, pose: np.ndarray) -> np.ndarray:
        """Height of the part's lowest point above z = 0, (T,)."""
        g, R, z = part.geometry, pose[:, :3, :3], pose[:, 2, 3]
        if isinstance(g, coal.Cylinder):
            az = np.abs(R[:, 2, 2])
            return z - g.halfLength * az - g.radius * np.sqrt(np.maximum(0.0, 1.0 - az * az))
        if isinstance(g, coal.Box):
            return z - np.abs(R[:, 2, :]) @ np.asarray(g.halfSide)
        return z - float(g.radius)

    def _pair_distances(self, a: _Part, b: _Part, Ta: np.ndarray, Tb: np.ndarray,
                        threshold_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact distances where they matter: returns (time indices evaluated, distances).

        Every time whose lower bound is under the threshold is evaluated (so violations are
        exact at every time); elsewhere every ``_STRIDE``-th time whose bound is under the
        smallest distance found so far, then all times within a stride of that minimum."""
        lower = _lower_bound(a, b, Ta, Tb)
        n = lower.size
        coarse = np.zeros(n, dtype=bool)
        coarse[::_STRIDE] = True
        coarse[-1] = True
        done: dict[int, float] = {}

        def exact(k: int) -> float:
            if k not in done:
                done[k] = _distance(a.geometry, Ta[k], b.geometry, Tb[k])
            return done[k]

        for k in np.flatnonzero(lower < threshold_m):
            exact(int(k))
        best = min(done.values(), default=math.inf)
        candidates = np.flatnonzero(coarse & (lower >= threshold_m))
        for k in candidates[np.argsort(lower[candidates], kind="stable")]:
            if lower[k] >= best:
                break
            best = min(best, exact(int(k)))
        if not done:
            exact(int(np.argmin(lower)))
        k_min = min(done, key=done.__getitem__)
        for k in range(max(0, k_min - _STRIDE), min(n, k_min + _STRIDE + 1)):
            if lower[k] < done[k_min]:
                exact(k)
        idx = np.fromiter(done, dtype=int)
        return idx, np.fromiter(done.values(), dtype=float, count=idx.size)

    def check_states(self, t_s: np.ndarray, q_rad: np.ndarray, base_pose_world: np.ndarray,
                     clearance_m: float = 0.02, self_clearance_m: float = 0.0,
                     tool_clearance_m: float | None = None) -> ClearanceResult:
        """Distances at the given states (T,), (T, nq), (T, 3). Thresholds: ``clearance_m``
        against the base's body, the floor and obstacles; ``self_clearance_m`` between arm
        links (the URDF's own housings sit millimetres apart); ``tool_clearance_m`` (when
        given) replaces ``clearance_m`` for the tool's rigid body against floor and obstacles."""
        start = time.perf_counter()
        t_s = np.asarray(t_s, dtype=float)
        poses = self.part_poses(np.asarray(q_rad, float), np.asarray(base_pose_world, float))
        parts = self.robot_parts + self.obstacles
        series: list[tuple[str, str, str, float, np.ndarray, np.ndarray]] = []

        def threshold(kind: str, part: _Part) -> float:
            if kind == "self":
                return self_clearance_m
            if kind != "body" and tool_clearance_m is not None and self.is_tool(part):
                return tool_clearance_m
            return clearance_m

        for i, j, kind in self.pairs:
            a = parts[i]
            b = parts[j] if j >= 0 else self.obstacles[-j - 1]
            Tb = poses[j] if j >= 0 else poses[len(self.robot_parts) - j - 1]
            thr = threshold(kind, a)
            idx, d = self._pair_distances(a, b, poses[i], Tb, thr)
            series.append((a.name, b.name, kind, thr, idx, d))
        if self.floor:
            for i, a in enumerate(self.robot_parts):
                if self._body_of[a.link] != self._base:
                    d = self._floor_distance(a, poses[i])
                    series.append((a.name, "floor", "floor", threshold("floor", a),
                                   np.arange(t_s.size), d))
        return _summarise(t_s, series, time.perf_counter() - start)

    def check_plan(self, plan: dict, rate_hz: float = 1000.0, **thresholds: float | None
                   ) -> ClearanceResult:
        """Check a plan as the service returns it, densely at ``rate_hz`` and at its samples."""
        t, q, base = dense_states(plan, rate_hz)
        return self.check_states(t, q, base, **thresholds)  # type: ignore[arg-type]


_STRIDE = 10
_REQUEST = coal.DistanceRequest()


def _distance(ga: coal.CollisionGeometry, Ta: np.ndarray, gb: coal.CollisionGeometry,
              Tb: np.ndarray) -> float:
    """coal's signed distance (negative: penetration depth) between two posed shapes."""
    return float(coal.distance(ga, coal.Transform3s(Ta[:3, :3], Ta[:3, 3]),
                               gb, coal.Transform3s(Tb[:3, :3], Tb[:3, 3]),
                               _REQUEST, coal.DistanceResult()))


def _box_point_distance(box: coal.Box, T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Distance (>= 0) from points p (N, 3) to posed boxes T (N, 4, 4)."""
    local = np.einsum("nji,nj->ni", T[:, :3, :3], p - T[:, :3, 3])
    return np.linalg.norm(np.maximum(np.abs(local) - np.asarray(box.halfSide), 0.0), axis=1)


def _lower_bound(a: _Part, b: _Part, Ta: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """A cheap lower bound of the pair's distance at every time: bounding spheres, and for a
    box the distance from the box to the other part's bounding sphere."""
    ca, cb = Ta[:, :3, 3], Tb[:, :3, 3]
    bound = np.linalg.norm(ca - cb, axis=1) - a.bound_m - b.bound_m
    if isinstance(a.geometry, coal.Box):
        bound = np.maximum(bound, _box_point_distance(a.geometry, Ta, cb) - b.bound_m)
    if isinstance(b.geometry, coal.Box):
        bound = np.maximum(bound, _box_point_distance(b.geometry, Tb, ca) - a.bound_m)
    return bound


def _summarise(t_s: np.ndarray, series: list, elapsed: float) -> ClearanceResult:
    minima: dict[tuple[str, str], tuple[float, float]] = {}
    kinds: dict[tuple[str, str], str] = {}
    violations: list[Violation] = []
    for a, b, kind, thr, idx, d in series:
        k = int(np.argmin(d))
        minima[(a, b)] = (float(d[k]), float(t_s[idx[k]]))
        kinds[(a, b)] = kind
        bad = np.zeros(t_s.size, dtype=bool)
        bad[idx[d < thr]] = True
        dist = np.full(t_s.size, np.inf)
        dist[idx] = d
        for lo, hi in _runs(bad):
            m = lo + int(np.argmin(dist[lo:hi]))
            violations.append(Violation(a, b, kind, thr, float(t_s[lo]), float(t_s[hi - 1]),
                                        float(dist[m]), float(t_s[m])))
    (pa, pb), (dmin, tmin) = min(minima.items(), key=lambda kv: kv[1][0])
    return ClearanceResult(dmin, (pa, pb), tmin, minima,
                           tuple(sorted(violations, key=lambda v: v.min_distance_m)),
                           int(t_s.size), elapsed, kinds)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges where ``mask`` holds."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _collision_names(root: ET.Element) -> dict[str, str]:
    """Pinocchio's geometry names (``<link>_<index>``) -> the URDF ``<collision name>``."""
    out = {}
    for link in root.iter("link"):
        for i, col in enumerate(link.iter("collision")):
            out[f"{link.attrib['name']}_{i}"] = col.get("name") or f"{link.attrib['name']}_{i}"
    return out


def _bodies(root: ET.Element) -> tuple[dict[str, str], set[frozenset[str]]]:
    """This check's own allowed-collision rule: each link's rigid body (links joined by fixed
    joints are one) and the pairs of bodies joined by a moving joint."""
    parent: dict[str, tuple[str, bool]] = {}
    for joint in root.iter("joint"):
        c, p = joint.find("child"), joint.find("parent")
        assert c is not None and p is not None
        parent[c.attrib["link"]] = (p.attrib["link"], joint.attrib["type"] == "fixed")
    body = {}
    for link in root.iter("link"):
        name = link.attrib["name"]
        while name in parent and parent[name][1]:
            name = parent[name][0]
        body[link.attrib["name"]] = name
    adjacent = {frozenset((body[c], body[p])) for c, (p, fixed) in parent.items() if not fixed}
    return body, adjacent


# --- the plan, densely ---------------------------------------------------------------------

def dense_states(plan: dict, rate_hz: float = 1000.0
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (T,), joints (T, nq) and base poses (T, 3) of a plan at ``rate_hz`` and its samples.

    Joints: cubic Hermite through the returned positions and velocities on each interval (what
    a trajectory controller given positions and velocities executes). Base: the exact arc of
    the command (v, omega) of row k held from t_k, started from the returned pose k.
    """
    t = np.asarray(plan["times"], dtype=float)
    q = np.asarray(plan["joints"]["positions"], dtype=float)
    qd = np.asarray(plan["joints"]["velocities"], dtype=float)
    poses = np.asarray(plan["base"]["poses"], dtype=float)
    cmd = np.asarray(plan["base"]["velocities"], dtype=float)
    dense = np.union1d(t, np.arange(t[0], t[-1], 1.0 / rate_hz))
    k = np.clip(np.searchsorted(t, dense, side="right") - 1, 0, t.size - 2)
    h = t[k + 1] - t[k]
    tau = dense - t[k]
    s = (tau / h)[:, None]
    h2 = h[:, None]
    q_dense = ((2 * s**3 - 3 * s**2 + 1) * q[k] + (s**3 - 2 * s**2 + s) * h2 * qd[k]
               + (-2 * s**3 + 3 * s**2) * q[k + 1] + (s**3 - s**2) * h2 * qd[k + 1])
    v, om = cmd[k, 0], cmd[k, 1]
    phi0 = poses[k, 2]
    phi = phi0 + om * tau
    turning = np.abs(om) > 1e-9
    safe = np.where(turning, om, 1.0)
    dx = np.where(turning, v / safe * (np.sin(phi) - np.sin(phi0)), v * tau * np.cos(phi0))
    dy = np.where(turning, -v / safe * (np.cos(phi) - np.cos(phi0)), v * tau * np.sin(phi0))
    base = np.stack([poses[k, 0] + dx, poses[k, 1] + dy, phi], axis=1)
    return dense, q_dense, base


def check_plan(plan: dict, robot: str, environment: dict | None = None, rate_hz: float = 1000.0,
               self_collision: bool = True, **thresholds: float | None) -> ClearanceResult:
    """One-call check of a plan against an ``environment`` dict as in the request
    (``floor``: bool, ``obstacles``: list of shape dicts)."""
    env = environment or {}
    checker = ClearanceChecker(robot, env.get("obstacles", ()), env.get("floor", True),
                               self_collision)
    return checker.check_plan(plan, rate_hz, **thresholds)
