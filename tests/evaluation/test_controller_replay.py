"""The controller-exact replay: JTC interpolation rules, base ticks and ramps, dense tracking,
singularity margins, and one real plan measured with them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evaluation.controller import (
    EXACT_BASE,
    MIR_OMEGA_ACCEL_MAX_RAD_S2,
    MIR_RAMPED_BASE,
    MIR_V_ACCEL_MAX_M_S2,
    TICKED_BASE,
    BaseController,
    Reference,
    _advance,
    _tick_starts,
    controller_sample,
    dense_times,
    jtc_sample,
    motion_from_answer,
    plan_own_sample,
    replay_base,
    replay_controllers,
    singularity_margins,
    to_world,
    tool_kinematics,
    tracking_errors,
)
from robots.frames import integrate_unicycle

ROBOT = "ur5e_mir100"
Q_COMFORT = np.array([1.5, -2.0, 1.6, 0.3, 1.2, 0.0])


def _duration(t_s: float) -> dict[str, int]:
    ns = round(t_s * 1e9)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def synthetic_answer(t_s: np.ndarray, qdd_rad_s2: np.ndarray, base_cmd: np.ndarray,
                     q0_rad: np.ndarray = Q_COMFORT, qd0_rad_s: np.ndarray | None = None,
                     ros_fields: tuple[str, ...] = ("velocities", "accelerations")
                     ) -> dict:
    """A plan answer whose rows integrate the held accelerations and commands exactly."""
    n = q0_rad.size
    q = [np.asarray(q0_rad, float)]
    qd = [np.zeros(n) if qd0_rad_s is None else np.asarray(qd0_rad_s, float)]
    for k, h in enumerate(np.diff(t_s)):
        q.append(q[-1] + qd[-1] * h + 0.5 * qdd_rad_s2[k] * h * h)
        qd.append(qd[-1] + qdd_rad_s2[k] * h)
    q, qd = np.stack(q), np.stack(qd)
    poses = integrate_unicycle(np.zeros(3), base_cmd, t_s)
    points = []
    for k in range(t_s.size):
        p = {"positions": q[k].tolist(), "time_from_start": _duration(t_s[k] - t_s[0])}
        p["velocities"] = qd[k].tolist() if "velocities" in ros_fields else []
        p["accelerations"] = qdd_rad_s2[k].tolist() if "accelerations" in ros_fields else []
        points.append(p)
    return {"robot": ROBOT, "times": t_s.tolist(),
            "joints": {"positions": q.tolist(), "velocities": qd.tolist(),
                       "accelerations": qdd_rad_s2.tolist()},
            "base": {"poses": poses.tolist(), "velocities": base_cmd.tolist()},
            "ros": {"joint_trajectory": {"points": points}}}


def _random_plan(seed: int = 0, n: int = 21, h_s: float = 0.2, **kw: object) -> dict:
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(n) * h_s, 9)
    qdd = rng.uniform(-1.0, 1.0, (n, 6))
    cmd = np.column_stack([0.2 + 0.05 * np.sin(t), 0.1 * np.cos(t)])
    return synthetic_answer(t, qdd, cmd, **kw)  # type: ignore[arg-type]


# ---- arm --------------------------------------------------------------------------------------
def test_cubic_hermite_reproduces_a_piecewise_constant_acceleration_plan_to_1e9_rad() -> None:
    motion = motion_from_answer(_random_plan(ros_fields=("velocities",)))
    t = dense_times(motion.t_s[0], motion.t_s[-1])
    q_plan, qd_plan, _ = plan_own_sample(motion, t)
    q_ctrl, qd_ctrl, _ = controller_sample(motion, t)  # points without accelerations: cubic
    assert np.abs(q_ctrl - q_plan).max() < 1e-9
    assert np.abs(qd_ctrl - qd_plan).max() < 1e-9


def test_quintic_through_held_accelerations_misses_the_plan_between_samples() -> None:
    motion = motion_from_answer(_random_plan())
    t = dense_times(motion.t_s[0], motion.t_s[-1])
    q_plan, _, _ = plan_own_sample(motion, t)
    q_quint, _, _ = controller_sample(motion, t)  # points with accelerations: quintic
    # the known mismatch: each segment ends on the next interval's acceleration
    assert np.abs(q_quint - q_plan).max() > 1e-4
    at_points = np.isin(np.round(t, 9), np.round(motion.t_s, 9))
    assert np.abs(q_quint - q_plan)[at_points].max() < 1e-12  # the points themselves agree


def test_quintic_reproduces_a_constant_acceleration_exactly() -> None:
    n = 11
    t = np.round(np.arange(n) * 0.2, 9)
    qdd = np.tile(np.array([0.3, -0.2, 0.1, 0.4, -0.5, 0.2]), (n, 1))
    motion = motion_from_answer(synthetic_answer(t, qdd, np.zeros((n, 2))))
    tt = dense_times(0.0, t[-1])
    assert np.abs(controller_sample(motion, tt)[0] - plan_own_sample(motion, tt)[0]).max() < 1e-9


def test_jtc_is_linear_without_velocities_and_holds_the_last_point() -> None:
    tp = np.array([0.0, 1.0, 2.0])
    q = np.array([[0.0], [1.0], [3.0]])
    qd = np.array([[5.0], [-5.0], [0.0]])
    pos, vel, _ = jtc_sample(tp, q, None, None, np.array([0.5, 1.5, 2.5]))
    assert pos[:, 0].tolist() == pytest.approx([0.5, 2.0, 3.0])
    assert vel[:, 0].tolist() == pytest.approx([1.0, 2.0, 0.0])
    pos, vel, _ = jtc_sample(tp, q, qd, None, np.array([0.5, 2.5]))
    # the Hermite cubic: h00 p0 + h10 v0 T + h01 p1 + h11 v1 T at s = 1/2
    assert pos[0, 0] == pytest.approx(0.5 * 0.0 + 0.125 * 5.0 + 0.5 * 1.0 - 0.125 * -5.0)
    assert (pos[1, 0], vel[1, 0]) == (3.0, 0.0)


# ---- base -------------------------------------------------------------------------------------
def _step_motion(dv_m_s: float, domega_rad_s: float) -> object:
    t = np.round(np.arange(11) * 0.2, 9)  # commands change on 50 Hz ticks
    cmd = np.zeros((t.size, 2))
    cmd[1:] = [dv_m_s, domega_rad_s]
    return motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)), cmd))


def test_ramped_base_lags_a_velocity_step_by_dv_squared_over_two_a() -> None:
    dv, dw = 0.27, 0.4
    motion = _step_motion(dv, dw)
    t_end = np.array([motion.t_s[-1]])
    ramped = replay_base(motion, t_end, BaseController(50.0, 2.0, 2.5)).pose_world[0]
    ticked = replay_base(motion, t_end, TICKED_BASE).pose_world[0]
    assert ticked[2] - ramped[2] == pytest.approx(dw**2 / (2 * 2.5), rel=1e-9)
    # straight-line check on the linear part alone (no turn)
    straight = _step_motion(dv, 0.0)
    r = replay_base(straight, t_end, BaseController(50.0, 2.0, 2.5)).pose_world[0]
    s = replay_base(straight, t_end, TICKED_BASE).pose_world[0]
    assert s[0] - r[0] == pytest.approx(dv**2 / (2 * 2.0), rel=1e-9)
    assert s[0] == pytest.approx(dv * (motion.t_s[-1] - 0.2), rel=1e-12)


def test_ticked_base_on_tick_aligned_commands_follows_the_exact_arcs() -> None:
    motion = motion_from_answer(_random_plan())
    t = dense_times(motion.t_s[0], motion.t_s[-1])
    exact = replay_base(motion, t, EXACT_BASE).pose_world
    ticked = replay_base(motion, t, TICKED_BASE).pose_world
    assert np.abs(exact - ticked).max() < 1e-12
    at = replay_base(motion, motion.t_s, EXACT_BASE).pose_world
    assert np.abs(at - motion.base_pose_world).max() < 1e-12


def test_ticks_between_command_changes_delay_the_base() -> None:
    # commands that change every 0.21 s are read up to 20 ms late by a 50 Hz controller
    t = np.round(np.arange(11) * 0.21, 9)
    cmd = np.column_stack([np.linspace(0.0, 0.5, t.size), np.zeros(t.size)])
    motion = motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)), cmd))
    end = np.array([t[-1]])
    lag = (replay_base(motion, end, EXACT_BASE).pose_world[0, 0]
           - replay_base(motion, end, TICKED_BASE).pose_world[0, 0])
    assert 0.0 < lag < 0.05 * 0.02 * (t.size - 1)  # each step of 0.05 m/s, at most a tick late


# ---- tracking and singularities ---------------------------------------------------------------
def _self_reference(motion: object) -> Reference:
    """A request whose samples are the plan's own tool poses: met exactly at the samples."""
    p, R = to_world(*tool_kinematics(ROBOT).tool_base(motion.q_rad), motion.base_pose_world)
    return Reference(t_s=motion.t_s, positions_world_m=p, rotations_world=R, mode="full")


def test_tracking_measures_between_samples_what_the_samples_hide() -> None:
    motion = motion_from_answer(_random_plan(ros_fields=("velocities",)))
    ref = _self_reference(motion)
    rep = replay_controllers(motion, ref)
    own = rep.tracking_plan_own
    assert own.position_error_at_samples_max_m < 1e-9
    assert own.orientation_error_at_samples_max_deg < 1e-5
    assert own.position_error_between_max_m > 1e-4  # curved joint motion, linear request
    assert np.min(np.abs(motion.t_s - own.t_position_error_between_max_s)) > 1e-3
    assert rep.plan_vs_cubic_max_rad < 1e-9 and rep.points_rule == "cubic"


def test_jazzy_rest_check_flags_a_moving_last_point() -> None:
    moving = replay_controllers(motion := motion_from_answer(_random_plan()),
                                _self_reference(motion))
    assert moving.first_point_at_rest and not moving.last_point_at_rest
    assert moving.last_point_speed_max_rad_s > 0.1


def test_singularity_margins_of_a_hand_made_configuration() -> None:
    q = np.array([[0.4, -1.2, 0.3, -0.9, 0.2, 0.7]])
    a2, a3, d5 = -0.425, -0.3922, 0.0997
    q2, q3, q4 = q[0, 1], q[0, 2], q[0, 3]
    shoulder = abs(a2 * math.cos(q2) + a3 * math.cos(q2 + q3) + d5 * math.sin(q2 + q3 + q4))
    m = singularity_margins(ROBOT, np.array([1.0]), q, q)
    assert m.wrist_abs_sin_q5_min == pytest.approx(math.sin(0.2))
    assert m.elbow_abs_sin_q3_min == pytest.approx(math.sin(0.3))
    assert m.shoulder_distance_min_m == pytest.approx(shoulder, rel=1e-9)
    # |det J| = |s3 s5 a2 a3 (a2 c2 + a3 c23 + d5 s234)|: the three margins are its factors
    assert m.manipulability_min == pytest.approx(
        abs(math.sin(0.3) * math.sin(0.2) * a2 * a3) * shoulder, rel=1e-9)
    assert m.samples_wrist_below == 0 and m.samples_elbow_below == 0


def test_a_stretched_elbow_is_counted_as_singular() -> None:
    q = np.array([[0.0, -1.0, 0.02, -1.0, 1.0, 0.0], [0.0, -1.0, 1.0, -1.0, 1.0, 0.0]])
    m = singularity_margins(ROBOT, np.array([0.0, 1.0]), q, q)
    assert m.samples_elbow_below == 1 and m.t_elbow_min_s == 0.0
    assert m.manipulability_min < 0.02 * singularity_margins(
        ROBOT, np.array([1.0]), q[1:], q[1:]).manipulability_min


def test_tracking_errors_read_the_request_at_its_own_stamps() -> None:
    ref = Reference(t_s=np.array([0.0, 1.0]), positions_world_m=np.array([[0, 0, 0], [1, 0, 0.]]),
                    rotations_world=None, mode="free")
    t = np.array([0.0, 0.5, 1.0])
    p = np.array([[0.0, 0, 0], [0.5, 0.003, 0], [1.0, 0.0, 0.001]])
    e = tracking_errors(ref, t, p, np.repeat(np.eye(3)[None], 3, axis=0))
    assert e.position_error_between_max_m == pytest.approx(0.003)
    assert e.t_position_error_between_max_s == 0.5
    assert e.position_error_at_samples_max_m == pytest.approx(0.001)


# ---- a real plan ------------------------------------------------------------------------------
def test_a_planned_ellipse_meets_its_samples_and_replays_exactly_with_the_cubic() -> None:
    from solver import PlanningProblem, plan
    from solver.trajectories import ellipse

    t, p, o = ellipse(n_samples=25, duration_s=5.0, semi_x_m=0.3, semi_z_m=0.15)
    r = plan(PlanningProblem(t, p, o, cyclic=True))
    assert r.success, r.message
    answer = synthetic_answer(t, np.asarray(r.qddot_rad_s2), np.asarray(r.base_cmd),
                              q0_rad=np.asarray(r.q_rad)[0], qd0_rad_s=np.asarray(r.qdot_rad_s)[0])
    answer["base"]["poses"] = np.asarray(r.base_pose_world).tolist()
    motion = motion_from_answer(answer)
    assert np.abs(motion.q_rad - np.asarray(r.q_rad)).max() < 1e-6  # the plan integrates
    ref = Reference(t_s=t, positions_world_m=p,
                    rotations_world=np.stack([_quat_matrix(x) for x in o]), mode="full")
    rep = replay_controllers(motion, ref)
    assert rep.tracking_plan_own.position_error_at_samples_max_m <= 1e-3 * (1 + 1e-3)
    assert rep.tracking_plan_own.orientation_error_at_samples_max_deg <= 0.5 * (1 + 1e-3)
    assert rep.plan_vs_cubic_max_rad < 1e-9
    assert (rep.tracking_plan_own.position_error_between_max_m
            >= rep.tracking_plan_own.position_error_at_samples_max_m)


def _quat_matrix(xyzw: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(xyzw).as_matrix()


def test_ramped_base_from_rest_lags_a_plan_that_starts_moving() -> None:
    t = np.round(np.arange(11) * 0.2, 9)
    cmd = np.column_stack([np.full(t.size, 0.3), np.zeros(t.size)])
    motion = motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)), cmd))
    end = np.array([t[-1]])
    moving = replay_base(motion, end, MIR_RAMPED_BASE).pose_world[0]
    rest = replay_base(motion, end, MIR_RAMPED_BASE, from_rest=True).pose_world[0]
    assert moving[0] - rest[0] == pytest.approx(0.3**2 / (2 * 2.0), rel=1e-9)


# ---- the base command stream ------------------------------------------------------------------
def _with_stream(answer: dict, t_rel_s: list[float], cmd: list[tuple[float, float]]) -> dict:
    answer["ros"]["base_commands"] = [
        {"time_from_start": _duration(t), "twist": {"linear": {"x": v, "y": 0.0, "z": 0.0},
                                                   "angular": {"x": 0.0, "y": 0.0, "z": w}}}
        for t, (v, w) in zip(t_rel_s, cmd, strict=True)]
    return answer


def test_the_stream_source_latches_ros_base_commands_at_the_ticks() -> None:
    t = np.round(np.arange(11) * 0.2, 9)
    answer = synthetic_answer(t, np.zeros((t.size, 6)), np.zeros((t.size, 2)))
    motion = motion_from_answer(_with_stream(answer, [0.0, 0.5], [(0.0, 0.0), (0.2, 0.1)]))
    end = np.array([t[-1]])
    pose = replay_base(motion, end, TICKED_BASE, source="stream").pose_world[0]
    want = integrate_unicycle(np.zeros(3), np.array([[0.2, 0.1]]), np.array([0.5, t[-1]]))[-1]
    assert pose == pytest.approx(want, abs=1e-12)
    assert replay_base(motion, end, TICKED_BASE).pose_world[0] == pytest.approx(np.zeros(3))
    with pytest.raises(ValueError, match="no base command stream"):
        replay_base(motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)),
                                                        np.zeros((t.size, 2)))),
                    end, TICKED_BASE, source="stream")


def test_a_driver_ticking_off_the_streams_clock_runs_the_base_late_by_its_phase() -> None:
    t = np.round(np.arange(11) * 0.2, 9)
    cmd = np.zeros((t.size, 2))
    cmd[1:, 0] = 0.3  # from 0.2 s on
    motion = motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)), cmd))
    end = np.array([t[-1]])
    on = replay_base(motion, end, TICKED_BASE).pose_world[0, 0]
    late = replay_base(motion, end, BaseController(tick_offset_s=0.007)).pose_world[0, 0]
    assert on - late == pytest.approx(0.3 * 0.007, rel=1e-9)


@pytest.fixture(scope="module", params=["triangle", "ellipse"])
def seed_replay(request: pytest.FixtureRequest) -> tuple[str, object]:
    """The service's answer for a seed path (100 samples, 20 s, cyclic) and its replay."""
    from app.convert import request_to_problem, result_to_body
    from app.examples import example
    from app.schemas import PlanRequest
    from evaluation.controller import reference_from_request
    from solver import plan

    req = example(request.param)
    problem = request_to_problem(PlanRequest.model_validate(req), max_samples=20000,
                                 max_solve_time_s=120)
    result = plan(problem)
    assert result.success, result.message
    code, answer = result_to_body(result, problem)
    assert code == 200
    return request.param, replay_controllers(motion_from_answer(answer),
                                             reference_from_request(req))


def test_a_mir_ramped_base_follows_the_answers_stream_within_a_millimetre(seed_replay) -> None:
    # issue 12: ramps at 2.0 m/s^2 and 2.5 rad/s^2, 50 Hz ticks on the stream's clock, against
    # the plan's own arcs; measured 0.37 / 0.07 mm at the base, 0.47 / 0.08 mm at the tool
    name, rep = seed_replay
    assert rep.base_commands_source == "stream"
    assert rep.base_lag_ramped_max_m < 1e-3, name
    assert rep.base_tool_offset_ramped_max_m < 1e-3, name  # heading times the arm's lever too
    # the plan's own commands, ramped the same way: 8.1 / 2.4 mm (the lags add up)
    assert rep.base_tool_offset_ramped_plan_commands_max_m > 2e-3, name


def _infinity_replay(**request: object) -> object:
    """The service's answer for the seed infinity symbol with ``request``'s fields, replayed."""
    from app.convert import request_to_problem, result_to_body
    from app.examples import example
    from app.schemas import PlanRequest
    from evaluation.controller import reference_from_request
    from solver import plan

    req = {**example("infinity"), **request}
    problem = request_to_problem(PlanRequest.model_validate(req), max_samples=20000,
                                 max_solve_time_s=120)
    result = plan(problem)
    assert result.success, result.message
    _, answer = result_to_body(result, problem)
    return replay_controllers(motion_from_answer(answer), reference_from_request(req))


def test_a_tighter_ramp_bound_keeps_the_ramped_base_within_it_and_its_ticks() -> None:
    # limits.base_ramp_error_m at a 0.1 mm tolerance: the driver's 50 Hz ticks add their own
    # a dt^2 / 8 (0.1 mm at 2 m/s^2) whatever the steps. Measured 0.102 mm at 0.1 mm; at the
    # default 1 mm the same path's base lags 0.25 mm. On the samples alone: samples inserted
    # between them (tracking.between_samples auto) shorten the steps too, and so do free knots.
    tight = {"tracking": {"position_tolerance_m": 1e-4, "between_samples": "off",
                          "knots": "off"}}
    ticks_m = MIR_V_ACCEL_MAX_M_S2 * (1.0 / 50.0) ** 2 / 8.0
    lag_m = _infinity_replay(**tight, limits={"base_ramp_error_m": 1e-4}).base_lag_ramped_max_m
    assert lag_m <= 1e-4 + ticks_m
    assert _infinity_replay(**tight).base_lag_ramped_max_m > 2.0 * lag_m


def test_the_answers_stream_asks_no_more_than_the_mir_drivers_accelerations(seed_replay) -> None:
    name, rep = seed_replay
    assert rep.base_command_accel_max_m_s2 <= MIR_V_ACCEL_MAX_M_S2 * (1 + 1e-9), name
    assert rep.base_command_accel_max_rad_s2 <= MIR_OMEGA_ACCEL_MAX_RAD_S2 * (1 + 1e-9), name
    # the tool's error with the ramped base is the exact base's, to a millimetre
    assert (rep.tracking_controller_ramped_base.position_error_between_max_m
            < rep.tracking_controller_exact_base.position_error_between_max_m + 1e-3), name


@pytest.mark.parametrize("ctrl", [TICKED_BASE, MIR_RAMPED_BASE,
                                  BaseController(50.0, 2.0, None, tick_offset_s=0.007)])
def test_a_base_replay_chains_its_ticks_as_advancing_tick_by_tick_does(
        ctrl: BaseController) -> None:
    """The ticks' poses, computed in one pass, against the base advanced one tick at a time
    from the first (each tick from the end of the one before), then on to every instant."""
    rng = np.random.default_rng(3)
    t = np.round(np.cumsum(np.r_[0.0, rng.uniform(0.13, 0.41, 30)]), 9)
    cmd = np.column_stack([rng.uniform(-0.5, 1.0, t.size), rng.uniform(-1.0, 1.0, t.size)])
    motion = motion_from_answer(synthetic_answer(t, np.zeros((t.size, 6)), cmd))
    t_eval = dense_times(float(t[0]), float(t[-1]), 97.0)
    replay = replay_base(motion, t_eval, ctrl)
    ticks = _tick_starts(t, ctrl, float(t[-1]))
    latched = cmd[np.clip(np.searchsorted(t, ticks + 1e-9, side="right") - 1, 0, t.size - 1)]
    rates = (ctrl.v_accel_max_m_s2 or math.inf, ctrl.omega_accel_max_rad_s2 or math.inf)
    pose, vel = motion.base_pose_world[:1].astype(float), latched[:1].astype(float)
    starts = []
    for j in range(ticks.size):
        starts.append((pose, vel))
        s = np.array([(ticks[j + 1] if j + 1 < ticks.size else ticks[j]) - ticks[j]])
        pose, vel = _advance(pose, vel, latched[j][None], rates, s, 16)
    k = np.clip(np.searchsorted(ticks, t_eval + 1e-12, side="right") - 1, 0, ticks.size - 1)
    expected = np.vstack([_advance(starts[j][0], starts[j][1], latched[j][None], rates,
                                   np.array([t_eval[i] - ticks[j]]), 16)[0]
                          for i, j in enumerate(k)])
    np.testing.assert_allclose(replay.pose_world, expected, rtol=0, atol=1e-12)
