"""The MuJoCo replay: the model (UR5e inertias, base joints), and a short plan in physics."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="the eval extra's mujoco")

from evaluation.controller import (  # noqa: E402
    MIR_RAMPED_BASE,
    TICKED_BASE,
    Reference,
    motion_from_answer,
    replay_controllers,
    to_world,
    tool_kinematics,
)
from evaluation.physics import (  # noqa: E402
    UR5E_LINKS,
    UR5E_TORQUE_RATINGS_NM,
    build_model,
    replay_physics,
)
from robots.frames import integrate_unicycle  # noqa: E402
from robots.spec import get_robot  # noqa: E402

ROBOT = "ur5e_mir100"
G = 9.81
PLACEHOLDER = ('<inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia '
               'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>')


def _placeholder_urdf() -> str:
    """The shipped URDF with every link's inertial replaced by the generator's placeholder."""
    text = get_robot(ROBOT).urdf_path.read_text()
    return re.sub(r"<inertial>.*?</inertial>", PLACEHOLDER, text, flags=re.S)


def _gravity_torques(model: mujoco.MjModel, q_arm: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[3:] = q_arm
    mujoco.mj_inverse(model, data)
    return data.qfrc_inverse[3:].copy()


def test_placeholder_inertias_become_the_ur5e_published_ones() -> None:
    model, source = build_model(ROBOT, urdf_text=_placeholder_urdf())
    assert source == "ur5e_published"
    arm_masses = [model.body(f"{n}_link").mass[0] for n in
                  ("shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3")]
    assert arm_masses == pytest.approx([link.mass_kg for link in UR5E_LINKS])  # no tool0 mass
    # Stretched out horizontally (q = 0) the lift and elbow joints hold each link's weight at
    # its centre of mass' horizontal distance, by hand from UR's published centres of mass:
    m1, m2, m3, m4, m5, m6 = (link.mass_kg for link in UR5E_LINKS)
    a2, a3 = 0.425, 0.3922
    lift = G * (m2 * (a2 - 0.2125) + m3 * (a2 + a3 - 0.15) + (m4 + m5 + m6) * (a2 + a3))
    elbow = G * (m3 * (a3 - 0.15) + (m4 + m5 + m6) * a3)
    tau = _gravity_torques(model, np.zeros(6))
    assert abs(tau[1]) == pytest.approx(lift, rel=1e-9)
    assert abs(tau[2]) == pytest.approx(elbow, rel=1e-9)
    assert abs(tau[0]) < 1e-9  # the pan axis is vertical


def test_shipped_urdf_inertias_agree_with_the_published_ones() -> None:
    shipped, _ = build_model(ROBOT)
    patched, _ = build_model(ROBOT, urdf_text=_placeholder_urdf())
    rng = np.random.default_rng(3)
    for q in rng.uniform(-3.0, 3.0, (5, 6)):
        data = [mujoco.MjData(m) for m in (shipped, patched)]
        full = [np.zeros((9, 9)), np.zeros((9, 9))]
        for m, d, f in zip((shipped, patched), data, full, strict=True):
            d.qpos[3:] = q
            mujoco.mj_inverse(m, d)
            mujoco.mj_fullM(m, d, f)
        assert np.abs(data[0].qfrc_inverse[3:] - data[1].qfrc_inverse[3:]).max() < 1e-9
        assert np.abs(full[0][3:, 3:] - full[1][3:, 3:]).max() < 1e-9


def test_mujoco_base_joints_put_the_arm_where_pinocchio_does() -> None:
    model, _ = build_model(ROBOT)
    data = mujoco.MjData(model)
    base = np.array([0.7, -0.4, 2.1])
    q = np.array([0.3, -1.1, 1.4, -0.6, 1.0, 0.5])
    data.qpos[:] = np.r_[base, q]
    mujoco.mj_kinematics(model, data)
    kin = tool_kinematics(ROBOT)
    import pinocchio as pin

    pin.framesForwardKinematics(kin.model, kin.data, q)
    M = kin.data.oMf[kin.model.getFrameId("wrist_3_link")]
    p, R = to_world(M.translation[None], M.rotation[None], base[None])
    body = model.body("wrist_3_link").id
    assert np.abs(data.xpos[body] - p[0]).max() < 1e-9
    assert np.abs(data.xmat[body].reshape(3, 3) - R[0]).max() < 1e-9


def _short_plan(dt_s: float = 0.2) -> tuple[object, Reference]:
    """4 s of smooth joint motion (held accelerations, samples ``dt_s`` apart) on a base
    turning along an arc; the request is the plan's own tool poses at its samples."""
    t = np.round(np.arange(round(4.0 / dt_s) + 1) * dt_s, 9)
    w = 2 * np.pi / 4.0
    amp = np.array([0.3, 0.2, 0.3, 0.3, 0.3, 0.5])
    qdd = -amp * w**2 * np.cos(w * (t[:, None] + 0.1))  # a sine's acceleration, held
    q0 = np.array([1.5, -2.0, 1.6, 0.3, 1.2, 0.0])
    qd0 = np.zeros(6)
    q, qd = [q0], [qd0]
    for k in range(t.size - 1):
        q.append(q[-1] + qd[-1] * dt_s + 0.5 * qdd[k] * dt_s**2)
        qd.append(qd[-1] + qdd[k] * dt_s)
    q, qd = np.stack(q), np.stack(qd)
    cmd = np.column_stack([0.3 * np.sin(np.pi * t / 4.0) ** 2, np.full(t.size, 0.2)])
    poses = integrate_unicycle(np.zeros(3), cmd, t)
    points = [{"positions": q[k].tolist(), "velocities": qd[k].tolist(), "accelerations": [],
               "time_from_start": {"sec": int(t[k]), "nanosec": round((t[k] % 1) * 1e9)}}
              for k in range(t.size)]
    answer = {"robot": ROBOT, "times": t.tolist(),
              "joints": {"positions": q.tolist(), "velocities": qd.tolist(),
                         "accelerations": qdd.tolist()},
              "base": {"poses": poses.tolist(), "velocities": cmd.tolist()},
              "ros": {"joint_trajectory": {"points": points}}}
    motion = motion_from_answer(answer)
    p, R = to_world(*tool_kinematics(ROBOT).tool_base(q), poses)
    return motion, Reference(t_s=t, positions_world_m=p, rotations_world=R, mode="full")


def test_feed_forward_servos_track_a_short_plan_within_a_millimetre_below_ratings() -> None:
    motion, ref = _short_plan()
    with_ff = replay_physics(motion, ref, base=MIR_RAMPED_BASE)
    without = replay_physics(motion, ref, base=MIR_RAMPED_BASE, feed_forward=False)
    assert with_ff.tool_vs_plan_max_m < 1e-3
    # against the request, physics adds next to nothing to the ideal joints on the same base
    ideal = replay_controllers(motion, ref).tracking_controller_ramped_base
    assert abs(with_ff.tracking.position_error_between_max_m
               - ideal.position_error_between_max_m) < 1e-4
    assert with_ff.base_error_max_m < 1e-4
    assert without.tool_vs_plan_max_m > 5 * with_ff.tool_vs_plan_max_m  # gravity sag and lag
    assert with_ff.torque_to_rating_max < 1.0
    assert all(t < r for t, r in zip(with_ff.torque_max_nm, UR5E_TORQUE_RATINGS_NM, strict=True))
    assert with_ff.torque_max_nm[1] > 10.0  # the shoulder holds the arm up: torques are real


def test_a_base_velocity_step_kicks_the_shoulder_more_than_a_ramped_one() -> None:
    motion, ref = _short_plan()
    stepped = replay_physics(motion, ref, base=TICKED_BASE)
    ramped = replay_physics(motion, ref, base=MIR_RAMPED_BASE)
    # unramped ticks change the base's velocity within one millisecond step: a rigid base's
    # kick, several times the ramped base's load on the shoulder
    assert stepped.torque_max_nm[1] > 2 * ramped.torque_max_nm[1]


def test_a_planned_seed_ellipse_stays_stable_and_below_ratings_in_physics() -> None:
    # the seed's ellipse folds the arm over the pan axis (its inertia falls to a fifteenth of
    # the one the gains are set for): an explicitly integrated servo damping diverged there
    from solver import PlanningProblem, plan
    from solver.trajectories import ellipse

    t, p, o = ellipse()
    r = plan(PlanningProblem(t, p, o, cyclic=True))
    assert r.success, r.message
    q, qd, qdd = (np.asarray(a) for a in (r.q_rad, r.qdot_rad_s, r.qddot_rad_s2))
    points = [{"positions": q[k].tolist(), "velocities": qd[k].tolist(),
               "accelerations": qdd[k].tolist(),
               "time_from_start": {"sec": int(t[k]), "nanosec": round((t[k] % 1) * 1e9)}}
              for k in range(t.size)]
    motion = motion_from_answer({
        "robot": ROBOT, "times": t.tolist(),
        "joints": {"positions": q.tolist(), "velocities": qd.tolist(),
                   "accelerations": qdd.tolist()},
        "base": {"poses": np.asarray(r.base_pose_world).tolist(),
                 "velocities": np.asarray(r.base_cmd).tolist()},
        "ros": {"joint_trajectory": {"points": points}}})
    from scipy.spatial.transform import Rotation

    ref = Reference(t_s=t, positions_world_m=p, rotations_world=Rotation.from_quat(o).as_matrix(),
                    mode="full")
    rep = replay_physics(motion, ref)
    assert rep.tool_vs_plan_max_m < 1e-3
    assert max(rep.joint_error_max_rad) < 1e-3
    assert rep.torque_to_rating_max < 1.0


def test_the_simulated_base_follows_the_command_stream_the_answer_sends() -> None:
    # Samples 0.25 s apart fall between the driver's 50 Hz ticks: the plan's rows latched at
    # the ticks act up to 20 ms late, the answer's stream (shaped for the ticks and the
    # ramps) does not. The robot's driver gets the stream, so the simulated base does too.
    from solver.base_commands import command_stream

    motion, ref = _short_plan(dt_s=0.25)
    stream = command_stream(motion.t_s, motion.base_cmd_world, 2.0, 2.5)
    motion = dataclasses.replace(motion, stream_t_s=stream.t_s, stream_cmd=np.column_stack(
        [stream.v_m_s, stream.omega_rad_s]))
    sent = replay_physics(motion, ref)
    rows = replay_physics(motion, ref, base_source="plan")
    ideal = replay_controllers(motion, ref).tracking_controller_ramped_base
    assert sent.base_commands_source == "stream" and rows.base_commands_source == "plan"
    assert abs(sent.tracking.position_error_between_max_m
               - ideal.position_error_between_max_m) < 1e-4
    # at the samples (between them the request is the chord of this arc-shaped plan)
    assert sent.tracking.position_error_at_samples_max_m < 0.2 * (
        rows.tracking.position_error_at_samples_max_m)
