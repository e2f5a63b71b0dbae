"""The planner's collision model of a robot: spheres on the arm, boxes (and spheres) on the base.

Everything is in SI units and in link frames: an arm :class:`Sphere`'s centre is in its URDF
link's frame, a :class:`Box` is fixed to the base and given in ``base_footprint`` (the base frame:
on the floor at the wheel-axle centre, x forward, z up). Plain data, no CasADi: the NLP builds its
own signed distances from it (sphere-sphere, sphere-box, sphere-plane).

Why the model is conservative (the union of a link's spheres encloses its URDF collision shapes;
``tests/robots/test_geometry.py`` samples points on and inside every shape to check it):

- Arm spheres are derived from the URDF's ``<collision>`` cylinders at run time. A link whose
  longest cylinder is longer than twice its diameter (upper arm, forearm, tool) gets a chain of
  spheres along that cylinder's axis, one per ~0.14 m; any other link gets one sphere at the
  centre of the smallest ball around its shapes. Each sphere's radius is the largest distance from
  its centre to the shapes' sample points that lie nearer to it than to the link's other centres
  (points every <= 2.5 mm on every surface and a 5 mm grid inside), plus ``_PAD_M``, which is
  larger than the distance from any point of a shape to its nearest sample.
- Body boxes are the base's URDF boxes as they are and the arm's base cylinder as its bounding
  box. Body spheres cover each box cell by cell with the cells' circumscribed spheres.

Which pairs the planner keeps apart, as MoveIt's SRDF does:

- never: links of one rigid body (joined by fixed joints: ``base_footprint`` and ``base_link``;
  ``wrist_3_link``, ``tool0`` and ``tool_tip``) and links adjacent in the tree;
- never: the link pairs in :data:`NEVER_IN_CONTACT`, found by sampling 3000 uniform random joint
  configurations within the joint limits with coal on the URDF's shapes, in which the pair never
  came closer than a few millimetres (the test re-samples and fails if one does touch);
- of the remaining link pairs, a sphere pair only if it comes within :data:`KEEP_WITHIN_M` in
  ``_SAMPLES`` random configurations (farther pairs cannot bind for any sane margin), and not if
  its spheres overlap in every one (no configuration separates them: an artefact of the spheres'
  size next to a small gap; the exact re-check still watches those links). The same sampling picks
  the arm spheres that can reach the floor and the (arm sphere, body box) pairs.

The sampling uses a fixed seed, so every process builds the same model.
"""

from __future__ import annotations

import hashlib
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from robots.spec import RobotSpec

Vec3 = tuple[float, float, float]

KEEP_WITHIN_M = 0.10
_SAMPLES = 20000
_SEED = 11
_PAD_M = 0.0025
_SURFACE_STEP_M = 0.002
_VOLUME_STEP_M = 0.005
_CHAIN_SPACING_M = 0.14
_BODY_CELL_M = 0.30

# Link pairs whose URDF shapes never touch at any joint configuration (see the module docstring).
NEVER_IN_CONTACT: dict[str, frozenset[frozenset[str]]] = {
    arm: frozenset(frozenset(p) for p in pairs) for arm, pairs in {
        "ur5e": (("base_link", "upper_arm_link"), ("forearm_link", "wrist_2_link"),
                 ("wrist_1_link", "wrist_3_link"), ("wrist_1_link", "tool0"),
                 ("wrist_2_link", "tool0")),
        "ur10e": (("base_link", "upper_arm_link"), ("wrist_1_link", "wrist_3_link"),
                  ("wrist_1_link", "tool0"), ("wrist_2_link", "tool0")),
    }.items()
}


@dataclass(frozen=True)
class Sphere:
    """A sphere fixed to ``link``: centre in that link's frame (m), radius (m)."""

    name: str
    link: str
    center_m: Vec3
    radius_m: float


@dataclass(frozen=True)
class Box:
    """A box fixed to the base: centre (m) and orientation (rpy, rad) in ``link``
    (``base_footprint``), edge lengths ``size_m`` (m)."""

    name: str
    link: str
    center_m: Vec3
    size_m: Vec3
    rpy_rad: Vec3


@dataclass(frozen=True)
class RobotGeometry:
    """The planner's collision model of one robot (see the module docstring for why each part
    is conservative). Pair and index tuples index ``arm_spheres`` and ``body_boxes``."""

    robot: str
    arm_spheres: tuple[Sphere, ...]
    body_boxes: tuple[Box, ...]
    body_spheres: tuple[Sphere, ...]
    self_pairs: tuple[tuple[int, int], ...]
    body_pairs: tuple[tuple[int, int], ...]
    floor_spheres: tuple[int, ...]
    tool_spheres: tuple[int, ...]

    def as_dict(self) -> dict:
        """A JSON-ready description (lists and floats only), for ``GET /robots/{name}``."""
        out = asdict(self)
        for key in ("self_pairs", "body_pairs"):
            out[key] = [list(p) for p in out[key]]
        for key in ("floor_spheres", "tool_spheres"):
            out[key] = list(out[key])
        for key in ("arm_spheres", "body_spheres", "body_boxes"):
            out[key] = [{k: list(v) if isinstance(v, tuple) else v for k, v in item.items()}
                        for item in out[key]]
        out["units"] = "m, rad; sphere centres in their link's frame, boxes in base_footprint"
        out["keep_within_m"] = KEEP_WITHIN_M
        return out


# --- the URDF's shapes ----------------------------------------------------------------------

@dataclass(frozen=True)
class _Shape:
    kind: str                 # "cylinder" (dims = radius, length; along local z) or "box"
    pose_in_link: np.ndarray  # 4x4, the shape's frame in its link's frame
    dims: tuple[float, ...]
    name: str


def _rpy_matrix(rpy: Vec3) -> np.ndarray:
    return pin.rpy.rpyToMatrix(*rpy)


def _transform(xyz: Vec3, rpy: Vec3) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T


def _floats(text: str | None, default: str = "0 0 0") -> tuple[float, ...]:
    return tuple(float(x) for x in (text or default).split())


def _urdf_shapes(root: ET.Element) -> dict[str, list[_Shape]]:
    """Every link's ``<collision>`` primitives (mesh-free URDFs only)."""
    out: dict[str, list[_Shape]] = {}
    for link in root.iter("link"):
        shapes = out.setdefault(link.attrib["name"], [])
        for i, col in enumerate(link.iter("collision")):
            origin = col.find("origin")
            xyz = _floats(origin.get("xyz") if origin is not None else None)
            rpy = _floats(origin.get("rpy") if origin is not None else None)
            geom = col.find("geometry")
            assert geom is not None and len(geom) == 1, "one primitive per <collision>"
            prim = geom[0]
            if prim.tag == "cylinder":
                dims = (float(prim.attrib["radius"]), float(prim.attrib["length"]))
            elif prim.tag == "box":
                dims = _floats(prim.attrib["size"])
            else:
                raise ValueError(f"unsupported collision primitive {prim.tag!r}")
            name = col.get("name") or f"{link.attrib['name']}_{i}"
            shapes.append(_Shape(prim.tag, _transform(xyz, rpy), dims, name))  # type: ignore[arg-type]
    return out


def _rigid_bodies(root: ET.Element) -> tuple[dict[str, str], set[frozenset[str]]]:
    """Each link's rigid body (named by its top link: links joined by fixed joints are one body)
    and the pairs of bodies joined by a moving joint."""
    parent_of: dict[str, tuple[str, str]] = {}
    for joint in root.iter("joint"):
        child, parent = joint.find("child"), joint.find("parent")
        assert child is not None and parent is not None
        parent_of[child.attrib["link"]] = (parent.attrib["link"], joint.attrib["type"])

    def body(link: str) -> str:
        while link in parent_of and parent_of[link][1] == "fixed":
            link = parent_of[link][0]
        return link

    bodies = {link.attrib["name"]: body(link.attrib["name"]) for link in root.iter("link")}
    adjacent = {frozenset((bodies[c], bodies[p])) for c, (p, kind) in parent_of.items()
                if kind != "fixed"}
    return bodies, adjacent


# --- points on the shapes and the spheres around them ----------------------------------------

def _cylinder_points(radius: float, length: float) -> np.ndarray:
    """Points on the surface (every <= _SURFACE_STEP_M) and inside (a _VOLUME_STEP_M grid) of a
    cylinder along z centred at the origin."""
    step = _SURFACE_STEP_M
    zs = np.linspace(-length / 2, length / 2, max(2, math.ceil(length / step) + 1))
    n_around = max(8, math.ceil(2 * math.pi * radius / step))
    ang = np.linspace(0.0, 2 * math.pi, n_around, endpoint=False)
    ring = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    side = np.concatenate([np.repeat(ring, zs.size, axis=0), np.tile(zs, ang.size)[:, None]],
                          axis=1)
    caps = []
    for rho in np.linspace(0.0, radius, max(2, math.ceil(radius / step) + 1)):
        n = max(1, math.ceil(2 * math.pi * rho / step))
        a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        for z in (-length / 2, length / 2):
            caps.append(np.stack([rho * np.cos(a), rho * np.sin(a), np.full(n, z)], axis=1))
    g = np.arange(-radius, radius + 1e-12, _VOLUME_STEP_M)
    gz = np.arange(-length / 2, length / 2 + 1e-12, _VOLUME_STEP_M)
    vol = np.stack(np.meshgrid(g, g, gz, indexing="ij"), axis=-1).reshape(-1, 3)
    vol = vol[np.hypot(vol[:, 0], vol[:, 1]) <= radius]
    return np.concatenate([side, *caps, vol])


def _box_points(size: tuple[float, ...]) -> np.ndarray:
    """Points on the faces (every <= _SURFACE_STEP_M) and inside a box centred at the origin."""
    axes = [np.linspace(-s / 2, s / 2, max(2, math.ceil(s / _SURFACE_STEP_M) + 1)) for s in size]
    faces = []
    for k in range(3):
        i, j = [a for a in range(3) if a != k]
        u, v = np.meshgrid(axes[i], axes[j], indexing="ij")
        for w in (-size[k] / 2, size[k] / 2):
            p = np.zeros((u.size, 3))
            p[:, i], p[:, j], p[:, k] = u.ravel(), v.ravel(), w
            faces.append(p)
    return np.concatenate(faces)


def shape_points(shape: _Shape) -> np.ndarray:
    """Sample points of ``shape`` in its link's frame, (K, 3)."""
    local = (_cylinder_points(*shape.dims) if shape.kind == "cylinder"
             else _box_points(shape.dims))
    return local @ shape.pose_in_link[:3, :3].T + shape.pose_in_link[:3, 3]


def _radii(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Radius of each centre's sphere: farthest point nearer to it than to the others, + pad."""
    dist = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2)
    owner = np.argmin(dist, axis=1)
    return np.array([dist[owner == i, i].max(initial=0.0) for i in range(len(centres))]) + _PAD_M


def _minimax_centre(points: np.ndarray) -> np.ndarray:
    """Centre of a near-smallest ball around ``points`` (Badoiu-Clarkson iterations on every
    7th point: the centre only sets how large the sphere gets, its radius comes from them all)."""
    points = points[::7]
    c = 0.5 * (points.min(axis=0) + points.max(axis=0))
    for k in range(1, 300):
        far = points[np.argmax(np.linalg.norm(points - c, axis=1))]
        c = c + (far - c) / (k + 1)
    return c


def _link_spheres(shapes: list[_Shape]) -> list[tuple[np.ndarray, float]]:
    """Spheres whose union covers ``shapes`` (all on one link), link frame."""
    points = np.concatenate([shape_points(s) for s in shapes])
    cylinders = [s for s in shapes if s.kind == "cylinder"]
    longest = max(cylinders, key=lambda s: s.dims[1], default=None)
    if longest is None or longest.dims[1] <= 4 * longest.dims[0]:
        c = _minimax_centre(points)
        return [(c, float(_radii(points, c[None, :])[0]))]
    n = max(2, round(longest.dims[1] / _CHAIN_SPACING_M) + 1)
    ends = [longest.pose_in_link[:3, :3] @ np.array([0.0, 0.0, z]) + longest.pose_in_link[:3, 3]
            for z in (-longest.dims[1] / 2, longest.dims[1] / 2)]
    best: tuple[float, float, np.ndarray, np.ndarray] | None = None
    for inset in np.linspace(0.0, 0.5 / n, 6):  # centres from the very ends to the cells' middles
        frac = inset + (1 - 2 * inset) * np.arange(n) / (n - 1)
        centres = ends[0] + frac[:, None] * (ends[1] - ends[0])
        radii = _radii(points, centres)
        key = (float(radii.max()), float(radii.sum()))
        if best is None or key < best[:2]:
            best = (*key, centres, radii)
    assert best is not None
    return [(c, float(r)) for c, r in zip(best[2], best[3], strict=True)]


def _box_cover(name: str, box: Box) -> list[Sphere]:
    """Circumscribed spheres of a grid of cells (each <= _BODY_CELL_M) filling ``box``."""
    counts = [max(1, math.ceil(s / _BODY_CELL_M - 1e-9)) for s in box.size_m]
    cell = np.array(box.size_m) / counts
    R = _rpy_matrix(box.rpy_rad)
    out = []
    for idx in np.ndindex(*counts):
        local = (np.array(idx) + 0.5) * cell - np.array(box.size_m) / 2
        c = R @ local + np.array(box.center_m)
        out.append(Sphere(f"{name}_{len(out)}", box.link, _vec(c),
                          float(0.5 * np.linalg.norm(cell)) + 1e-9))
    return out


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


# --- sampled configurations ------------------------------------------------------------------

_AXIS_OF = {"RX": 0, "RY": 1, "RZ": 2}


def _link_poses(model: pin.Model, links: list[str], q: np.ndarray) -> dict[str, np.ndarray]:
    """(N, 4, 4) pose of each link in the base frame at the N configurations ``q`` (N, nq),
    walking the model's joints with numpy (all joints revolute about a frame axis)."""
    n = q.shape[0]
    joint_T = [np.broadcast_to(np.eye(4), (n, 4, 4))]
    for j in range(1, model.njoints):
        axis = _AXIS_OF[model.joints[j].shortname().removeprefix("JointModel")]
        c, s = np.cos(q[:, model.joints[j].idx_q]), np.sin(q[:, model.joints[j].idx_q])
        R = np.zeros((n, 4, 4))
        R[:, 3, 3] = 1.0
        i, k = [a for a in range(3) if a != axis]
        R[:, axis, axis] = 1.0
        R[:, i, i], R[:, i, k], R[:, k, i], R[:, k, k] = c, -s, s, c
        placement = model.jointPlacements[j].homogeneous
        joint_T.append(joint_T[model.parents[j]] @ placement @ R)
    out = {}
    for name in links:
        frame = model.frames[model.getFrameId(name)]
        out[name] = joint_T[frame.parentJoint] @ frame.placement.homogeneous
    return out


def _sphere_centres(spheres: tuple[Sphere, ...], poses: dict[str, np.ndarray]) -> np.ndarray:
    """(N, S, 3) sphere centres in the base frame."""
    return np.stack([poses[s.link][:, :3, :3] @ np.array(s.center_m) + poses[s.link][:, :3, 3]
                     for s in spheres], axis=1)


def _box_distance(points: np.ndarray, box: Box) -> np.ndarray:
    """Signed distance of base-frame points (..., 3) to ``box`` (negative inside)."""
    R = _rpy_matrix(box.rpy_rad)
    local = (points - np.array(box.center_m)) @ R
    excess = np.abs(local) - np.array(box.size_m) / 2
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
    return outside + np.minimum(excess.max(axis=-1), 0.0)


# --- the model -------------------------------------------------------------------------------

def _arm_name(spec: RobotSpec) -> str:
    return spec.name.split("_")[0]


def _body_boxes(shapes: dict[str, list[_Shape]], base_T: dict[str, np.ndarray]
                ) -> tuple[list[Box], list[str]]:
    """The base's shapes as boxes in base_footprint (a cylinder as its bounding box) and the
    URDF link each came from."""
    boxes, sources = [], []
    for link, T_link in base_T.items():
        for shape in shapes.get(link, []):
            T = T_link @ shape.pose_in_link
            size = (shape.dims if shape.kind == "box"
                    else (2 * shape.dims[0], 2 * shape.dims[0], shape.dims[1]))
            rpy = pin.rpy.matrixToRpy(T[:3, :3])
            boxes.append(Box(shape.name, "base_footprint", _vec(T[:3, 3]),
                             (float(size[0]), float(size[1]), float(size[2])), _vec(rpy)))
            sources.append(link)
    return boxes, sources


def _keep(d: np.ndarray) -> bool:
    """A sampled distance series binds sometimes: within reach of a margin, and not always < 0."""
    return bool(d.min() < KEEP_WITHIN_M and d.max() > 0.0)


@cache
def _robot_geometry(spec: RobotSpec) -> RobotGeometry:
    root = ET.parse(spec.urdf_path).getroot()
    shapes = _urdf_shapes(root)
    body_of, adjacent = _rigid_bodies(root)
    never = NEVER_IN_CONTACT[_arm_name(spec)]
    model = pin.buildModelFromUrdf(str(spec.urdf_path))
    base_body = body_of["base_footprint"]
    moving = [link for link in shapes if shapes[link] and body_of[link] != base_body]
    spheres = tuple(
        Sphere(f"{link}_{i}", link, _vec(c), r)
        for link in moving for i, (c, r) in enumerate(_link_spheres(shapes[link])))
    zero = _link_poses(model, list(shapes), np.zeros((1, model.nq)))
    base_links = [link for link in shapes if shapes[link] and body_of[link] == base_body]
    boxes, box_sources = _body_boxes(shapes, {link: zero[link][0] for link in base_links})

    def apart(a: str, b: str) -> bool:
        """The planner keeps links ``a`` and ``b`` apart (not one body, adjacent or never)."""
        ba, bb = body_of[a], body_of[b]
        return ba != bb and frozenset((ba, bb)) not in adjacent and frozenset((a, b)) not in never

    rng = np.random.default_rng(_SEED)
    lo, hi = np.array(spec.limits.q_min_rad), np.array(spec.limits.q_max_rad)
    q = lo + (hi - lo) * rng.random((_SAMPLES, model.nq))
    P = _sphere_centres(spheres, _link_poses(model, moving, q))
    radii = np.array([s.radius_m for s in spheres])
    self_pairs = tuple(
        (i, j) for i in range(len(spheres)) for j in range(i + 1, len(spheres))
        if apart(spheres[i].link, spheres[j].link)
        and _keep(np.linalg.norm(P[:, i] - P[:, j], axis=1) - radii[i] - radii[j]))
    body_pairs = tuple(
        (i, b) for i in range(len(spheres)) for b in range(len(boxes))
        if apart(spheres[i].link, box_sources[b])
        and _keep(_box_distance(P[:, i], boxes[b]) - radii[i]))
    floor = tuple(i for i in range(len(spheres)) if (P[:, i, 2] - radii[i]).min() < KEEP_WITHIN_M)
    tool_body = body_of[spec.ee_frame]
    tool = tuple(i for i, s in enumerate(spheres) if body_of[s.link] == tool_body)
    body_spheres = tuple(s for box in boxes for s in _box_cover(box.name, box))
    return RobotGeometry(spec.name, spheres, tuple(boxes), body_spheres, self_pairs, body_pairs,
                         floor, tool)


COLLISION_DIR = Path(__file__).resolve().parent / "collision"


def _urdf_digest(spec: RobotSpec) -> str:
    return hashlib.sha256(spec.urdf_path.read_bytes()).hexdigest()


def _from_dict(d: dict) -> RobotGeometry:
    def vec(v: list[float]) -> Vec3:
        return (float(v[0]), float(v[1]), float(v[2]))

    def spheres(items: list[dict]) -> tuple[Sphere, ...]:
        return tuple(Sphere(i["name"], i["link"], vec(i["center_m"]), float(i["radius_m"]))
                     for i in items)

    boxes = tuple(Box(i["name"], i["link"], vec(i["center_m"]), vec(i["size_m"]),
                      vec(i["rpy_rad"])) for i in d["body_boxes"])
    return RobotGeometry(d["robot"], spheres(d["arm_spheres"]), boxes,
                         spheres(d["body_spheres"]),
                         tuple((int(a), int(b)) for a, b in d["self_pairs"]),
                         tuple((int(a), int(b)) for a, b in d["body_pairs"]),
                         tuple(int(i) for i in d["floor_spheres"]),
                         tuple(int(i) for i in d["tool_spheres"]))


@cache
def robot_geometry(spec: RobotSpec) -> RobotGeometry:
    """The planner's collision model of ``spec``, once per robot and process.

    Read from the shipped ``robots/collision/<robot>.json`` when it was made from the URDF as
    it is now (its SHA-256 matches): building it samples 20000 configurations (1-3 s), too
    slow for every worker and CLI call. Otherwise built from the URDF
    (``python -m robots.geometry`` rewrites the files; a test holds them to a fresh build).
    """
    path = COLLISION_DIR / f"{spec.name}.json"
    if path.exists():
        data = json.loads(path.read_text())
        if data.get("urdf_sha256") == _urdf_digest(spec):
            return _from_dict(data)
    return _robot_geometry(spec)


def write_collision_files() -> list[Path]:
    """Build every registered robot's model from its URDF and write its JSON file."""
    from robots.spec import REGISTRY

    COLLISION_DIR.mkdir(exist_ok=True)
    out = []
    for spec in REGISTRY.values():
        data = {**_robot_geometry(spec).as_dict(), "urdf_sha256": _urdf_digest(spec)}
        path = COLLISION_DIR / f"{spec.name}.json"
        path.write_text(json.dumps(data, indent=1) + "\n")
        out.append(path)
    return out


if __name__ == "__main__":
    for written in write_collision_files():
        print(f"wrote {written}")
