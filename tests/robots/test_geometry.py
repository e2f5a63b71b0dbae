"""The planner's sphere model against the URDF's collision shapes (read by Pinocchio and coal)."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import coal
import numpy as np
import pinocchio as pin
import pytest

from robots.geometry import NEVER_IN_CONTACT, robot_geometry
from robots.spec import REGISTRY, get_robot

ROBOTS = sorted(REGISTRY)


def _models(robot: str) -> tuple[pin.Model, pin.GeometryModel]:
    model, collision, _ = pin.buildModelsFromUrdf(str(get_robot(robot).urdf_path))
    return model, collision


def _random_points(geom: coal.CollisionGeometry, n: int, rng: np.random.Generator
                   ) -> np.ndarray:
    """Uniform points inside and on the surface of a coal cylinder or box, its own frame."""
    if isinstance(geom, coal.Cylinder):
        r, h = geom.radius, geom.halfLength
        rho = r * np.sqrt(rng.random(n))
        rho[: n // 2] = r  # half of them on the side or the caps
        z = rng.uniform(-h, h, n)
        z[: n // 4] = rng.choice([-h, h], n // 4)
        rho[: n // 4] = r * np.sqrt(rng.random(n // 4))
        a = rng.uniform(0.0, 2 * math.pi, n)
        return np.stack([rho * np.cos(a), rho * np.sin(a), z], axis=1)
    assert isinstance(geom, coal.Box)
    half = np.asarray(geom.halfSide)
    p = rng.uniform(-1.0, 1.0, (n, 3)) * half
    face = rng.integers(0, 3, n // 2)
    p[np.arange(n // 2), face] = rng.choice([-1.0, 1.0], n // 2) * half[face]
    return p


def _link_pose(model: pin.Model, data: pin.Data, link: str) -> pin.SE3:
    return data.oMf[model.getFrameId(link)]


def _coverage_slack(points_base: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> float:
    """Smallest over the points of (largest over the spheres of radius - distance): >= 0 when
    every point lies inside the union."""
    gap = radii[None, :] - np.linalg.norm(points_base[:, None, :] - centres[None, :, :], axis=2)
    return float(gap.max(axis=1).min())


@pytest.mark.parametrize("robot", ROBOTS)
def test_each_arm_links_spheres_enclose_its_urdf_shapes_at_random_configurations(
        robot: str) -> None:
    model, collision = _models(robot)
    data = model.createData()
    geo = robot_geometry(get_robot(robot))
    rng = np.random.default_rng(7)
    worst = math.inf
    for _ in range(4):
        q = rng.uniform(-math.pi, math.pi, model.nq)
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, collision, collision.createData())
        gdata = collision.createData()
        pin.updateGeometryPlacements(model, data, collision, gdata)
        for k, obj in enumerate(collision.geometryObjects):
            link = model.frames[obj.parentFrame].name
            spheres = [s for s in geo.arm_spheres if s.link == link]
            if link in ("base_footprint", "base_link"):
                continue
            assert spheres, f"{link} has collision shapes but no spheres"
            M = gdata.oMg[k]
            pts = _random_points(obj.geometry, 4000, rng) @ M.rotation.T + M.translation
            L = _link_pose(model, data, link)
            centres = np.array([L.rotation @ s.center_m + L.translation for s in spheres])
            slack = _coverage_slack(pts, centres, np.array([s.radius_m for s in spheres]))
            assert slack >= 0.0, f"{robot} {obj.name}: a point {-slack:.4f} m outside"
            worst = min(worst, slack)
    print(f"{robot}: worst arm coverage slack {worst * 1e3:.2f} mm")


@pytest.mark.parametrize("robot", ROBOTS)
def test_body_boxes_enclose_the_base_shapes_and_body_spheres_enclose_the_boxes(
        robot: str) -> None:
    model, collision = _models(robot)
    data = model.createData()
    gdata = collision.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    pin.updateGeometryPlacements(model, data, collision, gdata)
    geo = robot_geometry(get_robot(robot))
    rng = np.random.default_rng(3)
    base = [k for k, o in enumerate(collision.geometryObjects)
            if model.frames[o.parentFrame].name in ("base_footprint", "base_link")]
    assert len(base) == len(geo.body_boxes) == 3
    for k in base:
        M = gdata.oMg[k]
        pts = _random_points(collision.geometryObjects[k].geometry, 4000, rng)
        pts = pts @ M.rotation.T + M.translation
        inside_some_box = np.zeros(len(pts), dtype=bool)
        for box in geo.body_boxes:
            R = pin.rpy.rpyToMatrix(*box.rpy_rad)
            local = (pts - np.array(box.center_m)) @ R
            inside_some_box |= np.all(np.abs(local) <= np.array(box.size_m) / 2 + 1e-9, axis=1)
        assert inside_some_box.all(), collision.geometryObjects[k].name
    centres = np.array([s.center_m for s in geo.body_spheres])
    radii = np.array([s.radius_m for s in geo.body_spheres])
    for box in geo.body_boxes:
        R = pin.rpy.rpyToMatrix(*box.rpy_rad)
        pts = _random_points(coal.Box(*box.size_m), 4000, rng) @ R.T + np.array(box.center_m)
        assert _coverage_slack(pts, centres, radii) >= 0.0, box.name


def _adjacent_links(robot: str) -> set[frozenset[str]]:
    root = ET.parse(get_robot(robot).urdf_path).getroot()
    return {frozenset((j.find("parent").attrib["link"], j.find("child").attrib["link"]))  # type: ignore[union-attr]
            for j in root.iter("joint")}


@pytest.mark.parametrize("robot", ROBOTS)
def test_pair_lists_leave_out_adjacent_links_and_the_shoulder_on_the_base(robot: str) -> None:
    geo = robot_geometry(get_robot(robot))
    adjacent = _adjacent_links(robot)
    links = [s.link for s in geo.arm_spheres]
    for i, j in geo.self_pairs:
        assert links[i] != links[j]
        assert frozenset((links[i], links[j])) not in adjacent, (links[i], links[j])
    assert {"upper_arm_link", "wrist_1_link"} <= {links[i] for p in geo.self_pairs for i in p}
    assert all(links[i] != "shoulder_link" for i, _ in geo.body_pairs)
    assert {links[i] for i, _ in geo.body_pairs} >= {"forearm_link", "wrist_3_link"}
    assert all(links[i] not in ("shoulder_link", "upper_arm_link") for i in geo.floor_spheres)
    assert {links[i] for i in geo.tool_spheres} <= {"wrist_3_link", "tool0"}
    assert 10 <= len(geo.arm_spheres) <= 20


@pytest.mark.parametrize("robot", ROBOTS)
def test_link_pairs_declared_never_in_contact_stay_apart_at_random_configurations(
        robot: str) -> None:
    model, collision = _models(robot)
    names = {k: model.frames[o.parentFrame].name for k, o in
             enumerate(collision.geometryObjects)}
    never = NEVER_IN_CONTACT[robot.split("_")[0]]
    for a in names:
        for b in names:
            if a < b and frozenset((names[a], names[b])) in never:
                collision.addCollisionPair(pin.CollisionPair(a, b))
    assert collision.collisionPairs, "no declared pair found in the URDF"
    data, gdata = model.createData(), collision.createData()
    rng = np.random.default_rng(5)
    closest = math.inf
    for _ in range(3000):
        pin.computeDistances(model, data, collision, gdata, rng.uniform(-math.pi, math.pi, 6))
        closest = min(closest, min(r.min_distance for r in gdata.distanceResults))
    assert closest > 0.0


@pytest.mark.parametrize("robot", ROBOTS)
def test_every_kept_pair_is_apart_at_the_nominal_posture(robot: str) -> None:
    spec = get_robot(robot)
    model, _ = _models(robot)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.array(spec.q_nominal_rad))
    geo = robot_geometry(spec)
    P = []
    for s in geo.arm_spheres:
        L = _link_pose(model, data, s.link)
        P.append(L.rotation @ s.center_m + L.translation)
    r = [s.radius_m for s in geo.arm_spheres]
    for i, j in geo.self_pairs:
        assert np.linalg.norm(P[i] - P[j]) > r[i] + r[j], (geo.arm_spheres[i], geo.arm_spheres[j])
    for i, b in geo.body_pairs:
        box = geo.body_boxes[b]
        local = (P[i] - np.array(box.center_m)) @ pin.rpy.rpyToMatrix(*box.rpy_rad)
        outside = np.linalg.norm(np.maximum(np.abs(local) - np.array(box.size_m) / 2, 0.0))
        assert outside > r[i], (geo.arm_spheres[i].name, box.name)
    for i in geo.floor_spheres:
        assert P[i][2] > r[i]


def test_as_dict_is_json_and_names_every_part() -> None:
    geo = robot_geometry(get_robot("ur5e_mir100_tool150"))
    d = json.loads(json.dumps(geo.as_dict()))
    assert len(d["arm_spheres"]) == len(geo.arm_spheres)
    assert d["arm_spheres"][0].keys() == {"name", "link", "center_m", "radius_m"}
    assert [b["name"] for b in d["body_boxes"]] == ["mir_body", "top_module", "arm_base"]
    assert d["body_boxes"][0]["size_m"] == [0.89, 0.58, 0.352]
    assert all(len(p) == 2 for p in d["self_pairs"] + d["body_pairs"])
    assert {geo.arm_spheres[i].link for i in d["tool_spheres"]} == {"wrist_3_link", "tool0"}


def test_the_model_is_the_same_in_every_build() -> None:
    from robots.geometry import _robot_geometry

    spec = get_robot("ur5e_mir100")
    first = robot_geometry(spec)
    _robot_geometry.cache_clear()
    assert robot_geometry(spec) == first


def test_the_shipped_collision_files_are_a_fresh_build_of_the_urdfs() -> None:
    # The planner reads robots/collision/*.json instead of sampling 20000 configurations in
    # every process; they must be what the URDFs give today (python -m robots.geometry).
    from robots.geometry import _robot_geometry, robot_geometry

    for spec in REGISTRY.values():
        assert robot_geometry(spec) == _robot_geometry(spec), spec.name
