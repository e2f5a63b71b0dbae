"""Arm-only inverse kinematics with the base pose fixed (Pinocchio, damped least squares).

Used where one sample's base pose is given: a fixed start in the planner's initial guess, and
the fixed starts the robustness generator places. Frames: the target is in the world, the base
pose is (x, y, phi) in the world (m, m, rad), joint angles in rad.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from robots.frames import rot_z
from robots.model import load_robot
from solver.problem import OrientationMode


def pin_model(robot: str) -> tuple:
    """(Pinocchio model, data, end-effector frame id, spec) of ``robot``'s one RobotModel."""
    kin = load_robot(robot)
    return kin.model, kin.data, kin.ee_frame_id, kin.spec


def arm_ik(robot: str, base_pose: np.ndarray, p_world: np.ndarray, R_world: np.ndarray,
           mode: OrientationMode, q_seed: np.ndarray, iters: int = 200
           ) -> tuple[np.ndarray, float, float]:
    """Damped least-squares arm IK with the base fixed; returns q, position and angle errors."""
    model, data, fid, _ = pin_model(robot)
    x, y, phi = base_pose
    Rz = rot_z(phi)
    p_b = Rz.T @ (np.asarray(p_world) - np.array([x, y, 0.0]))
    R_b = Rz.T @ R_world
    q = np.array(q_seed, dtype=float)
    for _ in range(iters):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        e_p = p_b - M.translation
        J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        if mode is OrientationMode.FULL:
            e_o = pin.log3(R_b @ M.rotation.T)
            e, Jr = np.concatenate([e_p, e_o]), J
        elif mode is OrientationMode.TOOL_AXIS:
            z, zd = M.rotation[:, 2], R_b[:, 2]
            e_o = np.cross(z, zd)
            e, Jr = np.concatenate([e_p, e_o]), J
        else:
            e, Jr = e_p, J[:3]
        if np.linalg.norm(e) < 1e-9:
            break
        dq = Jr.T @ np.linalg.solve(Jr @ Jr.T + 1e-6 * np.eye(Jr.shape[0]), e)
        q = q + np.clip(dq, -0.3, 0.3)
    pin.framesForwardKinematics(model, data, q)
    M = data.oMf[fid]
    pe = float(np.linalg.norm(p_b - M.translation))
    if mode is OrientationMode.FULL:
        ang = float(np.linalg.norm(pin.log3(R_b @ M.rotation.T)))
    elif mode is OrientationMode.TOOL_AXIS:
        ang = float(np.arccos(np.clip(M.rotation[:, 2] @ R_b[:, 2], -1, 1)))
    else:
        ang = 0.0
    return q, pe, math.degrees(ang)


