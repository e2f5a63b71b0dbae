"""A MuJoCo replay of a plan: joint servos with inverse-dynamics feed-forward, a driven base.

Model
    The project's own URDF (``robots.spec``) loaded by MuJoCo's URDF parser, contacts off (the
    body's clearance is another check). Where the URDF's arm links carry the generator's
    placeholder inertia (0.1 kg, 1e-4 kg m^2), the UR5e's published masses, centres of mass and
    inertia tensors are put in, in memory (:data:`UR5E_LINKS`); the URDF file is not touched.
    The base gets three joints on its root body (slide x, slide y, hinge about z, in that order,
    so qpos = (x, y, phi) is the base pose in the world).

Base
    Driven along the motion that :func:`evaluation.controller.replay_base` gives (by default the
    MiR-ramped 50 Hz controller) for the commands the answer sends the driver (its
    ``ros.base_commands`` stream when it has one, else the plan's rows, as the controller
    replay's ramped base; ``base_source`` overrides), by computed torque on its three joints:
    the whole-body inverse dynamics of the desired state plus a stiff PD
    (``base_bandwidth_hz``). The base then follows its path to micrometres while the arm feels
    the base's accelerations (and the base the arm's reactions), which a base pose overwritten
    per step (a mocap body) would hide: with a rigid kinematic base those accelerations are
    what loads the shoulder.

Arm
    The JointTrajectoryController's set points (cubic or quintic, as the points say) at 1 kHz;
    each joint servo applies ``tau = tau_ff + kp (q_d - q) + kd (qd_d - qd)``, the feed-forward
    from MuJoCo's inverse dynamics (``mj_inverse``) of the desired (q, qd, qdd) of the whole
    robot, the gains from a bandwidth (``servo_bandwidth_hz``) and the joint's own diagonal
    inertia at the first configuration, critically damped.

Outputs: the tool's tracking error against the request (Pinocchio FK of the simulated joints on
the simulated base), its distance from the plan's own motion, the joint torques against the
UR5e ratings (150, 150, 150, 28, 28, 28 Nm) with when their maxima occur.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from evaluation.controller import (
    ARM_RATE_HZ,
    MIR_RAMPED_BASE,
    BaseController,
    PlanMotion,
    Reference,
    TrackingErrors,
    controller_sample,
    dense_times,
    plan_own_sample,
    replay_base,
    to_world,
    tool_kinematics,
    tracking_errors,
)
from robots.spec import get_robot

UR5E_TORQUE_RATINGS_NM = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
ARM_LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
             "wrist_3_link")
BASE_JOINTS = ("base_x", "base_y", "base_yaw")
PLACEHOLDER_MASS_KG = 0.1
PLACEHOLDER_INERTIA_KG_M2 = 1e-4


@dataclass(frozen=True)
class LinkDynamics:
    """A link's mass (kg), its centre of mass in the link's DH frame (m) and the inertia tensor
    about the centre of mass in axes parallel to that frame (kg m^2: xx, xy, xz, yy, yz, zz)."""

    mass_kg: float
    com_dh_m: tuple[float, float, float]
    tensor_dh_kg_m2: tuple[float, float, float, float, float, float]


# UR5e: masses and centres of mass (in DH frames 1..6) as Universal Robots publishes them with
# its DH parameters; the tensors as ur_description ships them (its physical_parameters.yaml, in
# axes that its inertial frames align with these DH frames).
UR5E_LINKS = (
    LinkDynamics(3.761, (0.0, -0.02561, 0.00193),
                 (0.0070021, 0.00000073, -0.00001053, 0.00648091, 0.00049994, 0.00657286)),
    LinkDynamics(8.058, (0.2125, 0.0, 0.11336),
                 (0.01505885, -0.000054, 0.00000563, 0.33388086, -0.00000181, 0.33247207)),
    LinkDynamics(2.846, (0.15, 0.0, 0.0265),
                 (0.00399632, -0.00001365, 0.00137272, 0.07879254, -0.0000066, 0.0784851)),
    LinkDynamics(1.37, (0.0, -0.0018, 0.01634),
                 (0.00165491, -0.00000282, -0.00000438, 0.00135962, 0.00010157, 0.00126279)),
    LinkDynamics(1.3, (0.0, 0.0018, 0.01634),
                 (0.00135617, -0.00000274, 0.00000444, 0.00127827, -0.00005048, 0.00096614)),
    LinkDynamics(0.365, (0.0, 0.0, -0.001159),
                 (0.00018694, 0.00000006, -0.00000017, 0.00018908, -0.00000092, 0.00025756)),
)


# ---- the model --------------------------------------------------------------------------------
def _rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _floats(text: str | None) -> tuple[float, ...]:
    return tuple(float(x) for x in (text or "0 0 0").split())


def _is_placeholder(link: ET.Element) -> bool:
    inertial = link.find("inertial")
    if inertial is None:
        return False
    mass = float(inertial.find("mass").attrib["value"])  # type: ignore[union-attr]
    tensor = inertial.find("inertia").attrib  # type: ignore[union-attr]
    diag = [float(tensor[k]) for k in ("ixx", "iyy", "izz")]
    return mass == PLACEHOLDER_MASS_KG and all(d == PLACEHOLDER_INERTIA_KG_M2 for d in diag)


def _dh_frame_in_link(root: ET.Element, link: str) -> tuple[np.ndarray, np.ndarray]:
    """The DH frame of ``link``: the origin of the joint that hangs the next link on it."""
    for joint in root.iter("joint"):
        if joint.find("parent").attrib["link"] == link:  # type: ignore[union-attr]
            origin = joint.find("origin")
            attrs = origin.attrib if origin is not None else {}
            return (np.array(_floats(attrs.get("xyz"))),
                    _rpy_matrix(_floats(attrs.get("rpy"))))  # type: ignore[arg-type]
    raise ValueError(f"no joint hangs on {link!r}")


def _set_inertial(link: ET.Element, dyn: LinkDynamics, p_dh: np.ndarray, R_dh: np.ndarray
                  ) -> None:
    """Replace ``link``'s inertial by ``dyn`` moved from its DH frame into the link frame."""
    xx, xy, xz, yy, yz, zz = dyn.tensor_dh_kg_m2
    inertia = R_dh @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ R_dh.T
    com = p_dh + R_dh @ np.asarray(dyn.com_dh_m)
    for old in link.findall("inertial"):
        link.remove(old)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", value=repr(dyn.mass_kg))
    ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(c)) for c in com), rpy="0 0 0")
    names = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2),
             "izz": (2, 2)}
    ET.SubElement(inertial, "inertia", {k: repr(float(inertia[i, j]))
                                        for k, (i, j) in names.items()})


def urdf_with_dynamics(robot: str, urdf_text: str | None = None) -> tuple[str, str]:
    """The robot's URDF text (or ``urdf_text``) with real arm inertias, and their source.

    Placeholder masses on links other than the arm's and the root (the flange, a tool tip) are
    dropped: no phantom payload. Returns (text, "urdf") when the arm links have real inertias;
    with placeholders, the UR5e's published values put in, (text, "ur5e_published"). Other
    arms with placeholders raise ValueError.
    """
    if urdf_text is None:
        urdf_text = get_robot(robot).urdf_path.read_text()
    root = ET.fromstring(urdf_text)
    links = {link.attrib["name"]: link for link in root.iter("link")}
    root_link = next(iter(links))
    for name, link in links.items():
        if name not in ARM_LINKS and name != root_link and _is_placeholder(link):
            link.remove(link.find("inertial"))  # type: ignore[arg-type]
    if not any(_is_placeholder(links[name]) for name in ARM_LINKS):
        return ET.tostring(root, encoding="unicode"), "urdf"
    if not robot.startswith("ur5e"):
        raise ValueError(f"{robot}: placeholder inertias and no published values here")
    for name, dyn in zip(ARM_LINKS, UR5E_LINKS, strict=True):
        _set_inertial(links[name], dyn, *_dh_frame_in_link(root, name))
    return ET.tostring(root, encoding="unicode"), "ur5e_published"


def build_model(robot: str, timestep_s: float = 1.0 / ARM_RATE_HZ,
                urdf_text: str | None = None) -> tuple[mujoco.MjModel, str]:
    """The MuJoCo model (base joints first, then the arm's) and the inertias' source."""
    text, source = urdf_with_dynamics(robot, urdf_text)
    spec = mujoco.MjSpec.from_string(text)
    root = spec.worldbody.first_body()
    for name, kind, axis in (("base_x", mujoco.mjtJoint.mjJNT_SLIDE, [1, 0, 0]),
                             ("base_y", mujoco.mjtJoint.mjJNT_SLIDE, [0, 1, 0]),
                             ("base_yaw", mujoco.mjtJoint.mjJNT_HINGE, [0, 0, 1])):
        root.add_joint(name=name, type=kind, axis=axis)
    spec.option.timestep = timestep_s
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    model = spec.compile()
    names = [model.joint(i).name for i in range(model.njnt)]
    expected = list(BASE_JOINTS) + list(get_robot(robot).arm_joints)
    if names != expected:
        raise ValueError(f"unexpected MuJoCo joint order {names}")
    return model, source


# ---- the replay -------------------------------------------------------------------------------
@dataclass
class PhysicsReplay:
    """What :func:`replay_physics` measures (SI units; joint arrays in the spec's order)."""

    inertia_source: str
    points_rule: str
    servo_bandwidth_hz: float
    feed_forward: bool
    tracking: TrackingErrors  # the simulated tool against the request
    tool_vs_plan_max_m: float  # the simulated tool against the plan's own motion (same base)
    base_commands_source: str  # what drove the base: "stream" (ros.base_commands) or "plan"
    joint_error_max_rad: list[float]
    torque_max_nm: list[float]
    t_torque_max_s: list[float]
    torque_ratings_nm: list[float]
    torque_to_rating_max: float
    base_error_max_m: float

    def summary(self) -> dict[str, Any]:
        return asdict(self)


def _servo_gains(model: mujoco.MjModel, data: mujoco.MjData, bandwidth_hz: float,
                 base_bandwidth_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Critically damped PD gains from each joint's diagonal inertia at the current state."""
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    omega = np.full(model.nv, 2 * math.pi * bandwidth_hz)
    omega[:3] = 2 * math.pi * base_bandwidth_hz
    m = np.diag(full)
    return m * omega**2, 2.0 * m * omega


def _desired(motion: PlanMotion, t: np.ndarray, rule: str, base: BaseController,
             source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Desired whole-body qpos, qvel, qacc (M, 9): the base's replay of the commands of
    ``source`` (plan or stream), the JTC's set points."""
    q, qd, qdd = controller_sample(motion, t, rule)
    b = replay_base(motion, t, base, source=source)
    phi, v, w = b.pose_world[:, 2], b.velocity[:, 0], b.velocity[:, 1]
    bqd = np.column_stack([v * np.cos(phi), v * np.sin(phi), w])
    bqdd = np.zeros_like(bqd)
    bqdd[:-1] = np.diff(bqd, axis=0) / np.diff(t)[:, None]  # the mean over each step
    return (np.hstack([b.pose_world, q]), np.hstack([bqd, qd]), np.hstack([bqdd, qdd]))


def replay_physics(motion: PlanMotion, ref: Reference, *, rule: str = "auto",
                   base: BaseController = MIR_RAMPED_BASE, feed_forward: bool = True,
                   servo_bandwidth_hz: float = 10.0, base_bandwidth_hz: float = 25.0,
                   rate_hz: float = ARM_RATE_HZ, base_source: str | None = None
                   ) -> PhysicsReplay:
    """Simulate the plan in MuJoCo (module docstring) and measure tracking and torques.

    ``base_source``: the base's commands, "stream" or "plan"; None: the stream when the
    answer has one (what the robot's driver gets), else the plan's rows."""
    model, source = build_model(motion.robot, 1.0 / rate_hz)
    data, ideal = mujoco.MjData(model), mujoco.MjData(model)
    t = dense_times(float(motion.t_s[0]), float(motion.t_s[-1]), rate_hz)
    sent = base_source or ("stream" if motion.stream_t_s is not None else "plan")
    qpos_d, qvel_d, qacc_d = _desired(motion, t, rule, base, sent)
    data.qpos[:], data.qvel[:] = qpos_d[0], qvel_d[0]
    kp, kd = _servo_gains(model, data, servo_bandwidth_hz, base_bandwidth_hz)
    # The servo's damping -kd qd as the joints' own damping, which MuJoCo integrates
    # implicitly: where a joint's inertia falls far below the one its gains were set for (the
    # pan joint with the arm folded over it), an explicit damping term would go unstable.
    model.dof_damping[:] = kd
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    qpos = np.empty_like(qpos_d)
    tau = np.empty_like(qpos_d)
    for j in range(t.size):
        qpos[j] = data.qpos
        ff = np.zeros(model.nv)
        if feed_forward:
            ideal.qpos[:], ideal.qvel[:], ideal.qacc[:] = qpos_d[j], qvel_d[j], qacc_d[j]
            mujoco.mj_inverse(model, ideal)
            ff = ideal.qfrc_inverse - kd * qvel_d[j]  # mj_inverse also countered the damping
        data.qfrc_applied[:] = ff + kp * (qpos_d[j] - data.qpos) + kd * qvel_d[j]
        tau[j] = data.qfrc_applied - kd * data.qvel  # what the servo applies in all
        mujoco.mj_step(model, data)
    return _measure(motion, ref, t, qpos, qpos_d, tau, source, rule, servo_bandwidth_hz,
                    feed_forward, sent)


def _measure(motion: PlanMotion, ref: Reference, t: np.ndarray, qpos: np.ndarray,
             qpos_d: np.ndarray, tau: np.ndarray, source: str, rule: str, bandwidth_hz: float,
             feed_forward: bool, base_source: str) -> PhysicsReplay:
    kin = tool_kinematics(motion.robot)
    p_b, R_b = kin.tool_base(qpos[:, 3:])
    p_w, R_w = to_world(p_b, R_b, qpos[:, :3])
    # the request's stamps fall between simulation steps: read the state linearly between them
    inside = (t >= ref.t_s[0] - 1e-12) & (t <= ref.t_s[-1] + 1e-12)
    t_eval = np.union1d(t[inside], ref.t_s[(ref.t_s >= t[0]) & (ref.t_s <= t[-1])])
    q_eval = np.column_stack([np.interp(t_eval, t, qpos[:, c]) for c in range(qpos.shape[1])])
    errors = tracking_errors(ref, t_eval, *to_world(*kin.tool_base(q_eval[:, 3:]), q_eval[:, :3]))
    q_plan, _, _ = plan_own_sample(motion, t)
    p_plan, _ = to_world(*kin.tool_base(q_plan), qpos_d[:, :3])
    arm_tau = np.abs(tau[:, 3:])
    ratings = np.array(UR5E_TORQUE_RATINGS_NM)
    return PhysicsReplay(
        inertia_source=source,
        points_rule=rule if rule != "auto" else ("quintic" if motion.ros_qdd_rad_s2 is not None
                                                 else "cubic"),
        servo_bandwidth_hz=bandwidth_hz, feed_forward=feed_forward, tracking=errors,
        tool_vs_plan_max_m=float(np.linalg.norm(p_w - p_plan, axis=1).max()),
        base_commands_source=base_source,
        joint_error_max_rad=np.abs(qpos[:, 3:] - qpos_d[:, 3:]).max(axis=0).tolist(),
        torque_max_nm=arm_tau.max(axis=0).tolist(),
        t_torque_max_s=t[np.argmax(arm_tau, axis=0)].tolist(),
        torque_ratings_nm=ratings.tolist(),
        torque_to_rating_max=float((arm_tau.max(axis=0) / ratings).max()),
        base_error_max_m=float(np.linalg.norm(qpos[:, :2] - qpos_d[:, :2], axis=1).max()))
