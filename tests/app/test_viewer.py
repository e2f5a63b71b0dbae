"""The viewer's page and scene: one self-contained HTML file, data embedded, frames that put the
drawn robot where the plan says (tool frame at the plan's end-effector positions), shapes from the
URDF or a skeleton without them, obstacles of the request; the service's /viewer routes."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app import cli, examples
from app.viewer import PlanDataError, render_html, render_service_page, scene_data
from app.viewer.router import router
from app.viewer.scene import frame_indices, link_origins_world
from robots.spec import get_robot


def small_ellipse() -> dict:
    """The ellipse example at every third sample (34 samples, still closed): a quick plan."""
    request = examples.example("ellipse")
    request["trajectory"] = {k: v[::3] for k, v in request["trajectory"].items()}
    return request


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> tuple[dict, dict]:
    """A real plan of a small request, made by `mmplan plan` in this process."""
    folder = tmp_path_factory.mktemp("viewer")
    request_path = folder / "ellipse.json"
    request_path.write_text(json.dumps(small_ellipse()))
    assert cli.main(["plan", str(request_path), "--quiet"]) == 0
    plan = json.loads((folder / "ellipse.plan.json").read_text())
    return plan, json.loads(request_path.read_text())


def _embedded_scene(html: str) -> dict:
    match = re.search(r'<script id="scene-data" type="application/json">(.*?)</script>', html,
                      flags=re.S)
    assert match, "no embedded scene data"
    return json.loads(match.group(1))


def _compose(a: list[float], b: list[float]) -> pin.SE3:
    """body_pose * local_pose, as the page composes them ([x, y, z, qx, qy, qz, qw])."""
    def se3(p: list[float]) -> pin.SE3:
        quat = pin.Quaternion(p[6], p[3], p[4], p[5])  # w, x, y, z
        return pin.SE3(quat.normalized().matrix(), np.array(p[:3]))
    return se3(a) * se3(b)


def test_page_is_one_self_contained_file_with_the_scene_embedded(planned):
    plan, request = planned
    html = render_html(plan, request)
    # nothing is fetched: no external src/href, no link or script files, no CSS url() or @import
    assert not re.search(r'(src|href)\s*=\s*["\']?(https?:)?//', html, flags=re.I)
    assert "<link" not in html and not re.search(r"<script[^>]*\bsrc=", html)
    assert "@import" not in html and not re.search(r"url\(\s*['\"]?(https?:)?//", html)
    assert "cdn" not in html.lower().replace("cdna", "")
    # the page's own policy forbids any other load, and connects nowhere
    assert "default-src 'none'" in html and "connect-src 'none'" in html
    assert "REVISION" in html  # three.js itself is inside
    scene = _embedded_scene(html)
    assert scene == json.loads(json.dumps(scene_data(plan, request)))
    assert len(scene["paths"]["achieved"]) == len(plan["times"])


def test_drawn_tool_frame_is_at_the_plans_end_effector_positions(planned):
    plan, request = planned
    scene = scene_data(plan, request)
    tool = scene["tool"]
    assert tool["frame"] == get_robot(plan["robot"]).ee_frame
    achieved = np.asarray(plan["end_effector"]["positions"])
    for k, poses in zip(scene["frames"]["sample"], scene["frames"]["body_poses"], strict=True):
        drawn = _compose(poses[tool["body"]], tool["pose"]).translation
        assert np.linalg.norm(drawn - achieved[k]) < 5e-5, (k, drawn, achieved[k])


def test_base_body_is_the_plans_base_pose_on_the_floor(planned):
    plan, request = planned
    scene = scene_data(plan, request)
    for k, poses in zip(scene["frames"]["sample"], scene["frames"]["body_poses"], strict=True):
        x, y, phi = plan["base"]["poses"][k]
        qx, qy, qz, qw = poses[0][3:]
        assert poses[0][:3] == pytest.approx([x, y, 0.0], abs=1e-5)
        assert abs(qx) < 1e-5 and abs(qy) < 1e-5  # upright: a turn about z only
        assert math.remainder(2 * math.atan2(qz, qw) - phi, 2 * math.pi) == pytest.approx(
            0.0, abs=1e-4)


def test_tracking_error_series_is_the_distance_to_the_request(planned):
    plan, request = planned
    series = scene_data(plan, request)["series"]
    # against the request's interpolant at the plan's times (it may insert samples)
    t_req = np.asarray(request["trajectory"]["times"])
    p_req = np.asarray(request["trajectory"]["positions"])
    wanted = np.column_stack([np.interp(plan["times"], t_req, p_req[:, i]) for i in range(3)])
    expected_mm = 1e3 * np.linalg.norm(np.asarray(plan["end_effector"]["positions"]) - wanted,
                                       axis=1)
    assert series["position_error_mm"] == pytest.approx(expected_mm, abs=1e-3)
    assert max(series["position_error_mm"]) <= 1.0 + 1e-3  # the plan holds 1 mm
    assert "position_error_mm" not in scene_data(plan, None)["series"]  # needs the request


def test_frames_at_most_25_hz_and_capped_with_first_and_last_kept():
    t_s = np.arange(0.0, 10.0 + 1e-9, 0.01)  # 100 Hz
    picked = frame_indices(t_s)
    assert picked[0] == 0 and picked[-1] == len(t_s) - 1
    assert np.min(np.diff(t_s[picked[:-1]])) >= 0.04 - 1e-9
    assert len(picked) == 251
    capped = frame_indices(t_s, max_frames=50)
    assert len(capped) <= 50 and capped[0] == 0 and capped[-1] == len(t_s) - 1
    assert frame_indices(np.array([0.0, 0.2, 0.4])) == [0, 1, 2]  # a slow plan: every sample


def _urdf_without_geometry(folder: Path) -> Path:
    text = get_robot("ur5e_mir100").urdf_path.read_text()
    text = re.sub(r"<(visual|collision)\b[^>]*>.*?</\1>", "", text, flags=re.S)
    path = folder / "bare.urdf"
    path.write_text(text)
    return path


def _urdf_with_shapes(folder: Path) -> Path:
    """The bare URDF with a box on the base, a cylinder on the upper arm, a sphere on tool0."""
    text = _urdf_without_geometry(folder).read_text()
    shapes = {"base_footprint": '<box size="0.8 0.5 0.3"/>',
              "upper_arm_link": '<cylinder radius="0.06" length="0.4"/>',
              "tool0": '<sphere radius="0.02"/>'}
    for link, shape in shapes.items():
        geometry = (f'<visual><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry>{shape}</geometry>'
                    f'<material name="m_{link}"><color rgba="0.2 0.4 0.6 1"/></material></visual>')
        text = re.sub(rf'(<link name="{link}">)', rf"\1{geometry}", text)
        text = re.sub(rf'<link name="{link}"\s*/>', f'<link name="{link}">{geometry}</link>',
                      text)
    path = folder / "shapes.urdf"
    path.write_text(text)
    return path


def test_without_urdf_geometry_the_link_frames_are_drawn_as_a_skeleton(planned, tmp_path):
    plan, request = planned
    scene = scene_data(plan, request, urdf_path=_urdf_without_geometry(tmp_path))
    assert scene["geometry_source"] == "none" and scene["shapes"] == []
    names = [p["name"] for p in scene["skeleton"]["points"]]
    assert names[0] == "base_footprint" and "tool0" in names and "forearm_link" in names
    # a chain from the base to the tool: every link but the root has one parent edge
    children = sorted(j for _, j in scene["skeleton"]["edges"])
    assert children == list(range(1, len(names)))


def test_urdf_boxes_cylinders_spheres_are_drawn_on_their_links(planned, tmp_path):
    plan, request = planned
    scene = scene_data(plan, request, urdf_path=_urdf_with_shapes(tmp_path))
    assert scene["geometry_source"] == "visual"
    by_link = {s["link"]: s for s in scene["shapes"]}
    assert by_link["base_footprint"]["kind"] == "box"
    assert by_link["base_footprint"]["size"] == pytest.approx([0.8, 0.5, 0.3])
    assert by_link["upper_arm_link"]["kind"] == "cylinder"
    assert by_link["upper_arm_link"]["length"] == pytest.approx(0.4)
    assert by_link["tool0"]["kind"] == "sphere" and by_link["tool0"]["radius"] == 0.02
    assert by_link["tool0"]["rgba"] == pytest.approx([0.2, 0.4, 0.6, 1.0])
    assert scene["footprint"]["size_xy_m"] == pytest.approx([0.8, 0.5])
    # the sphere sits 0.1 m along tool0's z: drawn at the plan's tool pose times that offset
    sphere = by_link["tool0"]
    k = scene["frames"]["sample"][3]
    drawn = _compose(scene["frames"]["body_poses"][3][sphere["body"]], sphere["pose"])
    x, y, phi = plan["base"]["poses"][k]
    tool_rot = pin.Quaternion(*np.roll(plan["end_effector"]["orientations"][k], 1)).matrix()
    expected = np.asarray(plan["end_effector"]["positions"][k]) + tool_rot @ [0, 0, 0.1]
    assert np.linalg.norm(drawn.translation - expected) < 1e-4


def test_obstacles_of_the_request_are_in_the_scene(planned):
    plan, request = planned
    with_env = {**request, "environment": {"obstacles": [
        {"shape": "box", "center": [1.2, 0.0, 0.35], "size": [1.2, 0.8, 0.7], "yaw": 0.3},
        {"shape": "sphere", "center": [0.0, 1.0, 0.5], "radius": 0.2},
        {"shape": "cylinder", "center": [-1.0, 0.0, 1.0], "radius": 0.1, "height": 2.0}]}}
    obstacles = scene_data(plan, with_env)["obstacles"]
    assert [o["shape"] for o in obstacles] == ["box", "sphere", "cylinder"]
    assert obstacles[0]["yaw"] == 0.3 and obstacles[0]["size"] == [1.2, 0.8, 0.7]
    assert obstacles[2]["height"] == 2.0
    assert scene_data(plan, request)["obstacles"] == []


def test_text_in_the_plan_cannot_close_the_pages_script(planned):
    plan, request = planned
    hostile = {**plan, "message": "</script><script>alert(1)</script><!--"}
    html = render_html(hostile, request)
    assert html.count("</script>") == 3  # scene data, three.js source, the viewer module
    assert _embedded_scene(html)["message"] == hostile["message"]


def test_a_plan_without_trajectory_is_refused_with_its_status():
    failed = {"status": "unreachable", "robot": "ur5e_mir100", "times": [0.0, 1.0]}
    with pytest.raises(PlanDataError, match="unreachable"):
        render_html(failed)


def test_cyclic_flag_and_limits_for_the_page(planned):
    plan, request = planned
    scene = scene_data(plan, request)
    assert scene["cyclic"] is True
    limits = get_robot(plan["robot"]).limits
    assert scene["limits"]["q_max_rad"] == list(limits.q_max_rad)
    assert scene["tolerances"] == {"position_mm": pytest.approx(1.0),
                                   "orientation_deg": pytest.approx(0.5)}


@pytest.fixture(scope="module")
def client() -> TestClient:
    app = FastAPI()
    app.include_router(router)
    return TestClient(app)


def test_service_viewer_page_has_a_picker_and_fetches_only_its_own_origin(client):
    res = client.get("/viewer", params={"plan_id": "abc"})
    assert res.status_code == 200 and res.headers["content-type"].startswith("text/html")
    assert 'id="file"' in res.text and "connect-src 'self'" in res.text
    assert _embedded_scene(res.text) is None  # no plan inside: the page loads one
    assert res.text == render_service_page()


def test_service_scene_route_draws_a_posted_plan(client, planned):
    plan, request = planned
    res = client.post("/viewer/scene", json={"plan": plan, "request": request})
    assert res.status_code == 200
    assert res.json()["frames"]["sample"] == scene_data(plan, request)["frames"]["sample"]
    res = client.post("/viewer/scene", json={"plan": {"status": "infeasible",
                                                      "robot": "ur5e_mir100"}})
    assert res.status_code == 422 and "infeasible" in res.json()["message"]
    res = client.post("/viewer/scene", json={"plan": {**plan, "robot": "r2d2"}})
    assert res.status_code == 404 and "ur5e_mir100" in res.json()["known_robots"]
    # Valid JSON of the wrong shapes: a 422 saying it cannot be drawn, never a 500.
    for odd in ({"trajectory": [1]}, {"environment": "x"}, {"collision": "x"}):
        res = client.post("/viewer/scene", json={"plan": plan, "request": {**request, **odd}})
        assert res.status_code == 422 and "cannot draw" in res.json()["message"]


def test_stick_figure_for_pictures_ends_at_the_tool(planned):
    plan, _ = planned
    k = len(plan["times"]) // 3
    names, origins, edges = link_origins_world(plan, k)
    assert origins.shape == (len(names), 3)
    tool = get_robot(plan["robot"]).ee_frame
    assert np.linalg.norm(origins[names.index(tool)] - plan["end_effector"]["positions"][k]) < 1e-9
    assert origins[0] == pytest.approx([*plan["base"]["poses"][k][:2], 0.0])
    assert len(edges) == len(names) - 1
