"""The robot model, built once per robot and passed down: spec, Pinocchio model, CasADi FK.

A :class:`RobotModel` holds a robot's spec (joint names, limits, mount, frames), its Pinocchio
model and data (numeric kinematics) and the same chain in CasADi SX; :func:`load_robot` builds
each registered robot once per process. The planner, the service and the evaluation take this
object, never a robot's name.

Frames: ``*_base`` is the mobile base frame (the URDF root), ``*_world`` the world frame with the
base at pose (x, y, phi): ``p_world = [x, y, 0] + Rz(phi) p_base``, ``R_world = Rz(phi) R_base``.

The CasADi forward kinematics is built by walking the Pinocchio model (joint placements, joint
types and axes, the end-effector frame placement), because the PyPI ``pin`` wheels ship no
``pinocchio.casadi``. Where that module exists (conda-forge builds) it is used instead.
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np
import pinocchio as pin

from robots.frames import rot_z
from robots.spec import Limits, RobotSpec, get_robot

try:  # pragma: no cover - only on conda-forge installs
    import pinocchio.casadi as cpin  # type: ignore[import-not-found]
except ImportError:  # the PyPI wheels
    cpin = None


def _sx_axis_rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rotation by ``angle`` about the unit ``axis`` (Rodrigues), exact for the aligned axes."""
    c, s = ca.cos(angle), ca.sin(angle)
    x, y, z = (float(a) for a in axis)
    if (x, y, z) == (1.0, 0.0, 0.0):
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if (x, y, z) == (0.0, 1.0, 0.0):
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    if (x, y, z) == (0.0, 0.0, 1.0):
        return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))
    K = ca.SX(np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]))
    return ca.SX.eye(3) + s * K + (1 - c) * (K @ K)


_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]),
         "Z": np.array([0.0, 0.0, 1.0])}


def _sx_joint_motion(jm: pin.JointModel, qj: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The rotation and translation a one-dof joint adds at angle or offset ``qj``."""
    kind = jm.shortname()
    if kind.startswith("JointModelR") and kind[-1] in _AXES and "Unbounded" not in kind:
        return _sx_axis_rotation(_AXES[kind[-1]], qj), ca.SX.zeros(3)
    if kind == "JointModelRevoluteUnaligned":
        return _sx_axis_rotation(np.asarray(jm.axis).ravel(), qj), ca.SX.zeros(3)
    if kind.startswith("JointModelP") and kind[-1] in _AXES:
        return ca.SX.eye(3), ca.SX(_AXES[kind[-1]]) * qj
    if kind == "JointModelPrismaticUnaligned":
        return ca.SX.eye(3), ca.SX(np.asarray(jm.axis).ravel()) * qj
    raise NotImplementedError(f"joint type {kind} is not supported")


def _joint_axis(jm: pin.JointModel) -> np.ndarray:
    """The unit axis of a revolute joint in its own frame."""
    kind = jm.shortname()
    if kind == "JointModelRevoluteUnaligned":
        return np.asarray(jm.axis, dtype=float).ravel()
    if kind.startswith("JointModelR") and kind[-1] in _AXES:
        return _AXES[kind[-1]]
    raise NotImplementedError(f"joint type {kind} has no revolute axis")


class RobotModel:
    """One robot: its spec and the arm's forward kinematics in the base frame, numeric and
    symbolic (build with :func:`load_robot`)."""

    def __init__(self, spec: RobotSpec) -> None:
        self.spec = spec
        self.model = pin.buildModelFromUrdf(str(spec.urdf_path))
        names = tuple(self.model.names[1:])
        if names != spec.arm_joints:
            raise ValueError(f"{spec.name}: URDF joints {names} != spec joints {spec.arm_joints}")
        if self.model.nq != len(spec.arm_joints):
            raise ValueError(f"{spec.name}: only one-dof joints are supported (nq={self.model.nq})")
        if not self.model.existFrame(spec.ee_frame):
            raise ValueError(f"{spec.name}: URDF has no frame {spec.ee_frame!r}")
        self.ee_frame_id = self.model.getFrameId(spec.ee_frame)
        self.data = self.model.createData()
        self._height_range: tuple[float, float] | None = None
        q = ca.SX.sym("q", self.model.nq)
        p, R = self._sx_fk(q)
        # p_base (3), R_base (3x3), both of the end-effector frame in the base frame.
        self.fk_base = ca.Function("fk_base", [q], [p, R], ["q"], ["p", "R"])

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def limits(self) -> Limits:
        """The robot's default limits (a problem may override them)."""
        return self.spec.limits

    @property
    def arm_joints(self) -> tuple[str, ...]:
        return self.spec.arm_joints

    @property
    def n_joints(self) -> int:
        return self.spec.n_joints

    def __repr__(self) -> str:
        return f"RobotModel({self.spec.name!r})"

    def __reduce__(self) -> tuple:
        # Pickled as its name: a job sent to a solver worker carries a few bytes, not the
        # Pinocchio model and CasADi functions, and the worker uses its own built model.
        return load_robot, (self.spec.name,)

    # ---- symbolic -------------------------------------------------------------------------
    def _sx_fk(self, q: ca.SX) -> tuple[ca.SX, ca.SX]:
        if cpin is not None:  # pragma: no cover - conda-forge only
            cmodel = cpin.Model(self.model)
            cdata = cmodel.createData()
            cpin.framesForwardKinematics(cmodel, cdata, q)
            oMf = cdata.oMf[self.ee_frame_id]
            return oMf.translation, oMf.rotation
        rot, pos = self._sx_joint_placements(q)
        return self._sx_frame(rot, pos, self.ee_frame_id)

    def _sx_joint_placements(self, q: ca.SX) -> tuple[list[ca.SX], list[ca.SX]]:
        """Rotations and origins of every joint frame in the base frame (index 0: the root)."""
        model = self.model
        rot: list[ca.SX] = [ca.SX.eye(3)]
        pos: list[ca.SX] = [ca.SX.zeros(3)]
        for j in range(1, model.njoints):
            jm = model.joints[j]
            M = model.jointPlacements[j]
            parent = model.parents[j]
            R_pj = rot[parent] @ ca.SX(M.rotation)
            p_pj = pos[parent] + rot[parent] @ ca.SX(M.translation)
            R_j, t_j = _sx_joint_motion(jm, q[jm.idx_q])
            rot.append(R_pj @ R_j)
            pos.append(p_pj + R_pj @ t_j)
        return rot, pos

    def _sx_frame(self, rot: list[ca.SX], pos: list[ca.SX], frame_id: int
                  ) -> tuple[ca.SX, ca.SX]:
        frame = self.model.frames[frame_id]
        j = frame.parentJoint
        R = rot[j] @ ca.SX(frame.placement.rotation)
        p = pos[j] + rot[j] @ ca.SX(frame.placement.translation)
        return p, R

    def points_base_sx(self, q: ca.SX, points: list[tuple[str, np.ndarray]]) -> ca.SX:
        """Base-frame positions (3 x K, SX) of points given in link frames: (link, xyz in m)."""
        rot, pos = self._sx_joint_placements(q)
        cols = []
        for link, xyz in points:
            p, R = self._sx_frame(rot, pos, self.model.getFrameId(link))
            cols.append(p + R @ ca.SX(np.asarray(xyz, dtype=float)))
        return ca.horzcat(*cols)

    def shoulder_distance_sx(self, q: ca.SX) -> ca.SX:
        """UR arms' shoulder singularity measure (m): the distance of the wrist_3 joint's
        origin from joint 1's axis within the arm's plane (the plane through that axis
        normal to joint 2's), signed; 0 where the shoulder is singular (the arm Jacobian's
        determinant has this factor, besides sin q3 and sin q5)."""
        rot, pos = self._sx_joint_placements(q)
        z1, z2 = rot[1] @ ca.SX(_joint_axis(self.model.joints[1])), rot[2] @ ca.SX(
            _joint_axis(self.model.joints[2]))
        radial = ca.cross(z2, z1)
        return ca.dot(radial, pos[6] - pos[1]) / ca.norm_2(radial)

    # ---- numeric --------------------------------------------------------------------------
    def ee_base(self, q_rad: np.ndarray) -> pin.SE3:
        """End-effector placement in the base frame (Pinocchio)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_rad, dtype=float))
        pin.updateFramePlacement(self.model, self.data, self.ee_frame_id)
        return self.data.oMf[self.ee_frame_id].copy()

    def ee_world(self, q_rad: np.ndarray, base_pose_world: np.ndarray) -> tuple[np.ndarray,
                                                                                 np.ndarray]:
        """End-effector position (3) and rotation (3x3) in the world, base at (x, y, phi)."""
        M = self.ee_base(q_rad)
        x, y, phi = (float(v) for v in base_pose_world)
        Rz = rot_z(phi)
        return np.array([x, y, 0.0]) + Rz @ M.translation, Rz @ M.rotation

    def arm_jacobian(self, q_rad: np.ndarray) -> np.ndarray:
        """6 x n Jacobian of the end-effector frame, base frame axes (LOCAL_WORLD_ALIGNED)."""
        q = np.asarray(q_rad, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self.ee_frame_id,
                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)

    def manipulability(self, q_rad: np.ndarray) -> float:
        """Yoshikawa's measure sqrt(det(J J^T)) of the arm Jacobian (frame-independent)."""
        J = self.arm_jacobian(q_rad)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def shoulder_base(self) -> np.ndarray:
        """Position of the second joint's origin (the shoulder) in the base frame, metres."""
        pin.forwardKinematics(self.model, self.data, np.zeros(self.model.nq))
        return self.data.oMi[min(2, self.model.njoints - 1)].translation.copy()

    def reach_bound_m(self) -> float:
        """An upper bound on the distance from the shoulder to the end effector, metres.

        The sum of the link translations after the shoulder: no configuration reaches further,
        so a target beyond it is unreachable for every base pose.
        """
        model = self.model
        total = 0.0
        for j in range(3, model.njoints):
            total += float(np.linalg.norm(model.jointPlacements[j].translation))
        total += float(np.linalg.norm(model.frames[self.ee_frame_id].placement.translation))
        return total


    def height_range_m(self) -> tuple[float, float]:
        """Lowest and highest end-effector height (base frame z, metres) over the joint box.

        Found by bounded local maximisation from several starts; a target outside this range
        (plus a small margin, see the caller) is out of reach for every base pose, since the
        base only moves in the floor plane.
        """
        if self._height_range is None:
            self._height_range = _height_range(self)
        return self._height_range


def _height_range(kin: RobotModel) -> tuple[float, float]:
    from scipy.optimize import minimize

    lim = kin.spec.limits
    bounds = list(zip(lim.q_min_rad, lim.q_max_rad, strict=True))
    rng = np.random.default_rng(0)
    out = []
    for sign in (1.0, -1.0):  # minimise z, then maximise it

        def f(q: np.ndarray, sign: float = sign) -> tuple[float, np.ndarray]:
            z = kin.ee_base(q).translation[2]
            return sign * z, sign * kin.arm_jacobian(q)[2]

        best = np.inf
        for _ in range(12):
            q0 = rng.uniform(lim.q_min_rad, lim.q_max_rad)
            res = minimize(f, q0, jac=True, method="L-BFGS-B", bounds=bounds)
            best = min(best, float(res.fun))
        out.append(sign * best)
    return out[0], out[1]


@cache
def load_robot(name: str) -> RobotModel:
    """The :class:`RobotModel` of a registered robot, built once per process (~10 ms);
    raises :class:`~robots.spec.UnknownRobotError`."""
    return RobotModel(get_robot(name))
