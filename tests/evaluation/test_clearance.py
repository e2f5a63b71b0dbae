"""The exact clearance check against hand-computed distances and a motion between samples."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from evaluation.clearance import ClearanceChecker, check_plan, dense_states
from robots.spec import get_robot

# The MiR100 body in the base frame (mir_description): x in [-0.407354, 0.482646], |y| <= 0.29.
MIR_FRONT_X = 0.037646 + 0.445
MIR_SIDE_Y = 0.29
ZERO_BASE = np.zeros((1, 3))


def _pose(robot: str, q: np.ndarray, frame: str) -> pin.SE3:
    model = pin.buildModelFromUrdf(str(get_robot(robot).urdf_path))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame)]


def _minimum(checker: ClearanceChecker, q: np.ndarray, base: np.ndarray, a: str, b: str
             ) -> float:
    result = checker.check_states(np.zeros(1), q[None, :], base)
    return result.minimum(a, b)[0]


def test_a_sphere_beyond_the_tool_tip_is_as_far_as_the_gap() -> None:
    robot = "ur5e_mir100_tool150"
    q = np.array([0.3, -1.2, 1.0, -0.4, 1.1, 0.2])
    tip = _pose(robot, q, "tool_tip")
    centre = tip.translation + 0.10 * tip.rotation[:, 2]  # 10 cm beyond the tip along the tool
    checker = ClearanceChecker(robot, [{"shape": "sphere", "center": centre.tolist(),
                                        "radius": 0.04}])
    assert _minimum(checker, q, ZERO_BASE, "tool", "obstacle[0]") == pytest.approx(0.06, abs=1e-6)


def test_a_yawed_box_corner_facing_the_mir_front_is_measured_from_the_corner() -> None:
    half_diag = 0.1 * math.sqrt(2)
    centre = [MIR_FRONT_X + 0.1 + half_diag, 0.0, 0.1]
    q = np.array(get_robot("ur5e_mir100").q_nominal_rad)
    turned = ClearanceChecker("ur5e_mir100", [{"shape": "box", "center": centre,
                                               "size": [0.2, 0.2, 0.2], "yaw": math.pi / 4}])
    square = ClearanceChecker("ur5e_mir100", [{"shape": "box", "center": centre,
                                               "size": [0.2, 0.2, 0.2], "yaw": 0.0}])
    assert _minimum(turned, q, ZERO_BASE, "mir_body", "obstacle[0]") == pytest.approx(0.1, abs=1e-6)
    assert _minimum(square, q, ZERO_BASE, "mir_body", "obstacle[0]") == pytest.approx(
        half_diag, abs=1e-6)


def test_an_upright_cylinder_beside_the_base_follows_the_base_pose() -> None:
    obstacle = {"shape": "cylinder", "center": [0.0, MIR_SIDE_Y + 0.35, 1.0], "radius": 0.1,
                "height": 2.0}
    checker = ClearanceChecker("ur5e_mir100", [obstacle])
    q = np.array(get_robot("ur5e_mir100").q_nominal_rad)
    assert _minimum(checker, q, ZERO_BASE, "mir_body", "obstacle[0]") == pytest.approx(0.25,
                                                                                      abs=1e-6)
    turned = np.array([[0.0, 0.0, math.pi / 2]])  # the MiR's front now faces +y
    expected = MIR_SIDE_Y + 0.35 - 0.1 - MIR_FRONT_X
    assert _minimum(checker, q, turned, "mir_body", "obstacle[0]") == pytest.approx(expected,
                                                                                   abs=1e-6)


def test_the_floor_distance_is_the_lowest_point_of_each_link() -> None:
    robot = "ur5e_mir100_tool150"
    model, collision, _ = pin.buildModelsFromUrdf(str(get_robot(robot).urdf_path))
    data, gdata = model.createData(), collision.createData()
    checker = ClearanceChecker(robot)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 6)
        base = np.array([[0.3, -0.2, rng.uniform(-math.pi, math.pi)]])
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, collision, gdata)
        result = checker.check_states(np.zeros(1), q[None, :], base)
        for k, obj in enumerate(collision.geometryObjects):
            if obj.name != "tool0_0":
                continue
            g, M = obj.geometry, gdata.oMg[k]
            ang = np.linspace(0.0, 2 * math.pi, 3601)
            rim = np.stack([g.radius * np.cos(ang), g.radius * np.sin(ang), np.zeros_like(ang)], 1)
            lowest = min((M.act(p + [0, 0, s * g.halfLength]))[2] for p in rim for s in (-1, 1))
            assert result.minimum("tool", "floor")[0] == pytest.approx(lowest, abs=1e-6)


def test_the_forearm_down_through_the_top_module_is_inside_the_mir() -> None:
    checker = ClearanceChecker("ur5e_mir100")
    q = np.array([-math.pi, math.pi / 2, 0.0, 0.0, 0.0, 0.0])  # upper arm and forearm hang down
    result = checker.check_states(np.zeros(1), q[None, :], ZERO_BASE)
    assert result.minimum("forearm_link_1", "mir_body")[0] < -0.05
    assert result.minimum("forearm_link_1", "top_module")[0] < -0.05
    assert result.min_clearance_m < -0.05
    assert result.by_kind()["body"][0] < -0.05 < result.by_kind()["floor"][0]
    assert not result.ok
    nominal = np.array(get_robot("ur5e_mir100").q_nominal_rad)
    assert checker.check_states(np.zeros(1), nominal[None, :], ZERO_BASE).ok


def _swing_plan(q_from: np.ndarray, q_to: np.ndarray, t_end_s: float = 1.0) -> dict:
    return {"times": [0.0, t_end_s],
            "joints": {"positions": [q_from.tolist(), q_to.tolist()],
                       "velocities": [[0.0] * 6, [0.0] * 6]},
            "base": {"poses": [[0.0, 0.0, 0.0]] * 2, "velocities": [[0.0, 0.0]] * 2}}


def test_a_collision_between_the_samples_is_found_by_the_dense_check() -> None:
    robot = "ur5e_mir100_tool150"
    q_mid = np.array([0.0, -1.2, 1.0, -0.4, 1.1, 0.2])
    tip = _pose(robot, q_mid, "tool_tip").translation
    env = {"floor": True, "obstacles": [{"shape": "sphere", "center": tip.tolist(),
                                         "radius": 0.05}]}
    plan = _swing_plan(q_mid - [0.6, 0, 0, 0, 0, 0], q_mid + [0.6, 0, 0, 0, 0, 0])
    checker = ClearanceChecker(robot, env["obstacles"])
    at_samples = checker.check_states(np.array(plan["times"]),
                                      np.array(plan["joints"]["positions"]), np.zeros((2, 3)))
    assert at_samples.ok
    dense = check_plan(plan, robot, env, rate_hz=1000.0)
    hits = [v for v in dense.violations if v.b == "obstacle[0]"]
    assert hits and min(v.min_distance_m for v in hits) < -0.04
    assert dense.pair[1] == "obstacle[0]"
    assert dense.t_s == pytest.approx(0.5, abs=2e-3)  # the joints pass q_mid half way
    assert dense.n_times == 1001


def test_the_dense_base_follows_the_commanded_arc() -> None:
    plan = _swing_plan(np.zeros(6), np.zeros(6))
    plan["base"]["velocities"] = [[1.0, math.pi / 2], [0.0, 0.0]]
    plan["base"]["poses"] = [[0.0, 0.0, 0.0], [2 / math.pi, 2 / math.pi, math.pi / 2]]
    t, q, base = dense_states(plan, 100.0)
    assert t[-1] == 1.0 and t.size == 101
    r = 2 / math.pi  # v / omega: a quarter circle about (0, r)
    assert np.allclose(np.hypot(base[:, 0], base[:, 1] - r), r, atol=1e-12)
    assert base[50] == pytest.approx([r * math.sin(math.pi / 4), r - r * math.cos(math.pi / 4),
                                      math.pi / 4])
    assert np.allclose(q, 0.0)


def test_joints_between_samples_follow_the_cubic_through_positions_and_velocities() -> None:
    plan = _swing_plan(np.zeros(6), np.ones(6), t_end_s=2.0)
    plan["joints"]["velocities"] = [[0.5] * 6, [0.5] * 6]  # a straight line: the cubic is exact
    t, q, _ = dense_states(plan, 1000.0)
    assert np.allclose(q, 0.5 * t[:, None], atol=1e-12)


def test_bad_obstacles_are_refused_naming_the_obstacle() -> None:
    with pytest.raises(ValueError, match="obstacle 1"):
        ClearanceChecker("ur5e_mir100", [{"shape": "sphere", "center": [0, 0, 1], "radius": 0.1},
                                         {"shape": "box", "center": [0, float("nan"), 0],
                                          "size": [1, 1, 1]}])
    with pytest.raises(ValueError, match="unknown shape"):
        ClearanceChecker("ur5e_mir100", [{"shape": "cone", "center": [0, 0, 0]}])
