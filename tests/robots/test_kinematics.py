"""The robot model: URDF against the published DH formula, CasADi FK against Pinocchio."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from robots.frames import rot_z
from robots.make_urdf import UR5E, UR10E, ArmDH, arm_on_mir100_urdf
from robots.model import RobotModel, load_robot
from robots.spec import REGISTRY, UnknownRobotError, get_robot

MOUNT = np.array([-0.26235, 0.1, 0.842])


def dh_fk(arm: ArmDH, q: np.ndarray) -> np.ndarray:
    """Standard DH: T = prod Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i), as UR publishes it."""
    T = np.eye(4)
    for qi, d, a, al in zip(q, arm.d_m, arm.a_m, arm.alpha_rad, strict=True):
        ct, st, ca_, sa = math.cos(qi), math.sin(qi), math.cos(al), math.sin(al)
        T = T @ np.array([[ct, -st * ca_, st * sa, a * ct], [st, ct * ca_, -ct * sa, a * st],
                          [0, sa, ca_, d], [0, 0, 0, 1.0]])
    return T


def world_by_formula(arm: ArmDH, q: np.ndarray, base: np.ndarray) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """p_world = [x, y, 0] + Rz(phi)(m + Rz(pi) p_dh(q)), R_world = Rz(phi) Rz(pi) R_dh(q)."""
    T = dh_fk(arm, q)
    Rphi = rot_z(base[2])
    p = np.array([base[0], base[1], 0.0]) + Rphi @ (MOUNT + rot_z(math.pi) @ T[:3, 3])
    return p, Rphi @ rot_z(math.pi) @ T[:3, :3]


@pytest.mark.parametrize(("robot", "arm"), [("ur5e_mir100", UR5E), ("ur10e_mir100", UR10E)])
def test_urdf_matches_the_dh_formula_at_random_configurations(robot: str, arm: ArmDH) -> None:
    rng = np.random.default_rng(1)
    kin = load_robot(robot)
    for _ in range(100):
        q = rng.uniform(-math.pi, math.pi, 6)
        base = rng.uniform([-5, -5, -math.pi], [5, 5, math.pi])
        p, R = kin.ee_world(q, base)
        p_ref, R_ref = world_by_formula(arm, q, base)
        assert np.max(np.abs(p - p_ref)) < 1e-9
        assert np.max(np.abs(R - R_ref)) < 1e-9


def test_ur5e_uses_the_published_a2_not_the_seed_table_typo() -> None:
    assert UR5E.a_m[1] == -0.425
    # Stretched horizontally (q = 0) the reach along the DH x axis is |a2| + |a3|.
    T = dh_fk(UR5E, np.zeros(6))
    assert T[0, 3] == pytest.approx(-(0.425 + 0.3922))


@pytest.mark.parametrize("robot", sorted(REGISTRY))
def test_casadi_fk_matches_pinocchio_at_100_random_configurations(robot: str) -> None:
    kin = load_robot(robot)
    rng = np.random.default_rng(2)
    model = pin.buildModelFromUrdf(str(get_robot(robot).urdf_path))
    data = model.createData()
    fid = model.getFrameId(get_robot(robot).ee_frame)
    for _ in range(100):
        q = rng.uniform(-2 * math.pi, 2 * math.pi, model.nq)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        p, R = kin.fk_base(q)
        assert np.max(np.abs(np.asarray(p).ravel() - data.oMf[fid].translation)) < 1e-10
        assert np.max(np.abs(np.asarray(R) - data.oMf[fid].rotation)) < 1e-10


def test_tool_offset_robot_puts_its_end_effector_along_tool0_z() -> None:
    plain, tool = load_robot("ur5e_mir100"), load_robot("ur5e_mir100_tool150")
    q = np.array([0.3, -1.2, 1.0, -0.4, 1.1, 0.7])
    M0, M1 = plain.ee_base(q), tool.ee_base(q)
    assert np.allclose(M1.translation, M0.translation + 0.15 * M0.rotation[:, 2], atol=1e-12)
    assert np.allclose(M1.rotation, M0.rotation, atol=1e-12)


def test_shipped_urdfs_are_what_the_generator_writes() -> None:
    text = arm_on_mir100_urdf(UR5E, "ur5e_mir100")
    assert get_robot("ur5e_mir100").urdf_path.read_text() == text


def test_unknown_robot_names_the_known_ones() -> None:
    with pytest.raises(UnknownRobotError) as err:
        get_robot("r2d2")
    assert "ur5e_mir100" in str(err.value)


def test_kinematics_rejects_a_spec_whose_frame_is_missing() -> None:
    from dataclasses import replace

    bad = replace(get_robot("ur5e_mir100"), ee_frame="no_such_frame")
    with pytest.raises(ValueError, match="no_such_frame"):
        RobotModel(bad)


def test_manipulability_vanishes_at_the_wrist_singularity() -> None:
    kin = load_robot("ur5e_mir100")
    assert kin.manipulability(np.array([0.0, -1.2, 1.0, -0.4, 0.0, 0.0])) < 1e-12
    assert kin.manipulability(np.array([0.0, -1.2, 1.0, -0.4, 1.2, 0.0])) > 1e-3


@pytest.mark.parametrize("robot", sorted(REGISTRY))
def test_spec_frames_come_from_the_urdf_and_include_the_end_effector(robot: str) -> None:
    spec = get_robot(robot)
    assert spec.frames[0] == "base_footprint"
    assert spec.ee_frame in spec.frames


@pytest.mark.parametrize(("robot", "arm"), [("ur5e_mir100", UR5E), ("ur10e_mir100", UR10E)])
def test_the_shoulder_distance_is_the_shoulder_factor_of_the_arm_jacobians_determinant(
        robot: str, arm: ArmDH) -> None:
    # det J = sin q3 sin q5 a2 a3 times the shoulder factor (up to sign) for UR arms.
    import casadi as ca

    kin = load_robot(robot)
    q_sx = ca.SX.sym("q", 6)
    shoulder = ca.Function("shoulder", [q_sx], [kin.shoulder_distance_sx(q_sx)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 6)
        J = pin.computeJointJacobian(kin.model, kin.data, q, 6)
        factor = np.linalg.det(J) / (math.sin(q[2]) * math.sin(q[4]) * arm.a_m[1] * arm.a_m[2])
        assert abs(float(shoulder(q))) == pytest.approx(abs(factor), abs=1e-9)
