"""Frames and motions shared by the planner and the service: rotations, the unicycle arc, laps.

The base pose in the world is (x, y, phi): translation in the floor plane (m) and heading (rad)
about world z. Quaternions are in ROS order [x, y, z, w]. The unicycle arc is written with
``sinc(omega h / 2)`` so that it is smooth through omega = 0, in numpy and in CasADi alike: the
chord has length ``v h sinc(omega h / 2)`` along the mean heading ``phi + omega h / 2``.

The independent re-check (``evaluation/recheck.py``) keeps its own copies of these on purpose.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation


def rot_z(phi_rad: float) -> np.ndarray:
    """The 3 x 3 rotation by ``phi_rad`` about z."""
    c, s = math.cos(phi_rad), math.sin(phi_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotate_xy(phi_rad: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Rows of floor-plane vectors ``xy`` (K, 2) each turned by its own ``phi_rad`` (K,)."""
    c, s = np.cos(phi_rad), np.sin(phi_rad)
    return np.column_stack([c * xy[:, 0] - s * xy[:, 1], s * xy[:, 0] + c * xy[:, 1]])


def _sinc(u: float) -> float:
    return 1.0 - u * u / 6.0 if u * u < 1e-8 else math.sin(u) / u


def unicycle_step(pose: np.ndarray, v_m_s: float, omega_rad_s: float, h_s: float) -> np.ndarray:
    """The exact pose after holding (v, omega) for ``h_s`` seconds from ``pose`` = (x, y, phi)."""
    x, y, phi = (float(c) for c in pose)
    u = 0.5 * omega_rad_s * h_s
    chord = v_m_s * h_s * _sinc(u)
    return np.array([x + chord * math.cos(phi + u), y + chord * math.sin(phi + u), phi + 2 * u])


def unicycle_step_sx(pose, v, omega, h):  # noqa: ANN001, ANN201 - CasADi symbols in and out
    """The same arc as :func:`unicycle_step` for CasADi symbols (SX or MX): [x, y, phi]."""
    import casadi as ca

    u = 0.5 * omega * h
    small = u * u < 1e-8  # a Taylor branch near 0; both branches are finite everywhere
    sinc = ca.if_else(small, 1.0 - u * u / 6.0, ca.sin(u) / ca.if_else(small, 1.0, u))
    chord = v * h * sinc
    return ca.vertcat(pose[0] + chord * ca.cos(pose[2] + u),
                      pose[1] + chord * ca.sin(pose[2] + u), pose[2] + 2 * u)


def unicycle_steps(pose: np.ndarray, v_m_s: np.ndarray, omega_rad_s: np.ndarray,
                   h_s: np.ndarray) -> np.ndarray:
    """:func:`unicycle_step` for arrays: row i from ``pose[i]`` (K, 3) with its own command
    and duration (K,), giving (K, 3)."""
    u = 0.5 * omega_rad_s * h_s
    small = u * u < 1e-8
    sinc = np.where(small, 1.0 - u * u / 6.0, np.sin(u) / np.where(small, 1.0, u))
    chord = v_m_s * h_s * sinc
    return np.column_stack([pose[:, 0] + chord * np.cos(pose[:, 2] + u),
                            pose[:, 1] + chord * np.sin(pose[:, 2] + u), pose[:, 2] + 2 * u])


def integrate_unicycle(pose0: np.ndarray, cmd: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Poses (N+1, 3) reached by holding row k of ``cmd`` (v, omega) over [t_k, t_k+1)."""
    poses = [np.asarray(pose0, dtype=float)]
    for k, h in enumerate(np.diff(t_s)):
        poses.append(unicycle_step(poses[-1], cmd[k, 0], cmd[k, 1], float(h)))
    return np.stack(poses)


def laps(phi_rad: np.ndarray) -> int:
    """Whole turns a heading series winds from its first to its last value."""
    return int(np.round((phi_rad[-1] - phi_rad[0]) / (2 * np.pi)))


def wrap_angle(a_rad: np.ndarray | float) -> np.ndarray | float:
    """Angles mapped into [-pi, pi)."""
    return (np.asarray(a_rad) + np.pi) % (2 * np.pi) - np.pi


def quat_xyzw_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from unit quaternions (..., 4) in [x, y, z, w] order."""
    # Written out (not scipy's Rotation, which renormalises): the planner's targets must not
    # move by rounding between releases.
    q = np.asarray(quat_xyzw, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def matrix_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) [x, y, z, w] with w >= 0 from rotation matrices (..., 3, 3)."""
    Rm = np.asarray(R, dtype=float)
    quat = Rotation.from_matrix(Rm.reshape(-1, 3, 3)).as_quat()
    quat *= np.where(quat[:, 3:4] < 0, -1.0, 1.0)
    return quat.reshape(Rm.shape[:-2] + (4,))
