"""The execution replay against cases computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from evaluation.execution import (
    integrate_base,
    quintic_coefficients,
    replay,
    sample_quintic_trajectory,
    waypoint_accelerations,
)
from robots.frames import matrix_to_quat_xyzw, unicycle_step
from robots.model import load_robot
from solver.problem import PlanningProblem


def test_constant_arc_is_exact() -> None:
    v, w = 0.5, 0.25
    x0, y0, p0 = 1.0, 2.0, 0.3
    t_s = np.array([0.0, 1.3, 4.0])
    cmd = np.array([[v, w], [v, w], [0.0, 0.0]])
    times = np.arange(2001) / 500.0  # 0 .. 4 s
    poses, applied = integrate_base(t_s, cmd, np.array([x0, y0, p0]), times, base_rate_hz=50.0)
    r = v / w
    x = x0 + r * (np.sin(p0 + w * times) - math.sin(p0))
    y = y0 - r * (np.cos(p0 + w * times) - math.cos(p0))
    assert np.allclose(poses[:, 0], x, atol=1e-10)
    assert np.allclose(poses[:, 1], y, atol=1e-10)
    assert np.allclose(poses[:, 2], p0 + w * times, atol=1e-12)
    assert np.allclose(applied[:-1], [v, w])  # the tick at the end reads the after-end row


def test_straight_line_and_quarter_turn() -> None:
    assert np.allclose(unicycle_step(np.array([0.0, 0.0, math.pi / 2]), 2.0, 0.0, 0.5),
                       [0.0, 1.0, math.pi / 2], atol=1e-12)
    # a quarter circle of radius 1 from the origin heading +x ends at (1, 1) heading +y
    end = unicycle_step(np.zeros(3), 1.0, 1.0, math.pi / 2)
    assert np.allclose(end, [1.0, 1.0, math.pi / 2], atol=1e-12)


def test_base_controller_samples_the_command_at_its_ticks() -> None:
    t_s = np.array([0.0, 0.01, 1.0])
    cmd = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    times = np.arange(501) / 500.0
    slow, _ = integrate_base(t_s, cmd, np.zeros(3), times, base_rate_hz=50.0)
    fast, _ = integrate_base(t_s, cmd, np.zeros(3), times, base_rate_hz=500.0)
    assert slow[-1, 0] == pytest.approx(0.02, abs=1e-12)  # the 50 Hz tick at 0 holds 20 ms
    assert fast[-1, 0] == pytest.approx(0.01, abs=1e-12)
    with pytest.raises(ValueError):
        integrate_base(t_s, cmd, np.zeros(3), times, base_rate_hz=20.0)


def test_velocity_lag_is_first_order() -> None:
    tau = 0.1
    t_s = np.array([0.0, 2.0])
    cmd = np.array([[1.0, 0.0], [1.0, 0.0]])
    times = np.arange(1001) / 500.0
    poses, applied = integrate_base(t_s, cmd, np.zeros(3), times, base_rate_hz=500.0,
                                    lag_s=tau)
    # x(t) = t - tau (1 - exp(-t / tau)) for a unit step through a first-order lag
    expected = times - tau * (1 - np.exp(-times / tau))
    assert np.allclose(poses[:, 0], expected, atol=2e-6)
    assert applied[0, 0] < 0.02 and applied[-1, 0] == pytest.approx(1.0, abs=1e-6)


def test_quintic_rest_to_rest() -> None:
    T = 2.0
    t_s = np.array([0.0, T])
    q = np.array([[0.0], [1.0]])
    zero = np.zeros((2, 1))
    times = np.linspace(0.0, T, 9)
    pos, vel, acc = sample_quintic_trajectory(t_s, q, zero, zero, times)
    s = times / T
    assert np.allclose(pos[:, 0], 10 * s**3 - 15 * s**4 + 6 * s**5, atol=1e-14)
    assert pos[4, 0] == pytest.approx(0.5)
    assert vel[4, 0] == pytest.approx(1.875 / T)  # 30 s^2 - 60 s^3 + 30 s^4 at s = 1/2
    assert acc[4, 0] == pytest.approx(0.0, abs=1e-12)
    assert acc[2, 0] == pytest.approx((60 * 0.25 - 180 * 0.25**2 + 120 * 0.25**3) / T**2)


def test_quintic_matches_its_end_conditions_and_reproduces_quintics() -> None:
    rng = np.random.default_rng(3)
    p0, v0, a0, p1, v1, a1 = rng.normal(size=(6, 4))
    T = 0.7
    c = quintic_coefficients(p0, v0, a0, p1, v1, a1, T)
    powers = T ** np.arange(6)
    assert np.allclose(powers @ c, p1)
    assert np.allclose((np.arange(1, 6) * T ** np.arange(5)) @ c[1:], v1)
    assert np.allclose((np.array([2, 6, 12, 20]) * T ** np.arange(4)) @ c[2:], a1)
    # a polynomial of degree 5 sampled with exact derivatives is reproduced between the points
    coef = np.array([0.3, -1.0, 0.5, 2.0, -0.7, 0.2])
    t_s = np.array([0.0, 0.4, 1.1, 1.5])
    def poly(t: np.ndarray, d: int) -> np.ndarray:
        return np.polyval(np.polyder(coef[::-1], d) if d else coef[::-1], t)
    times = np.linspace(0.0, 1.5, 301)
    pos, vel, acc = sample_quintic_trajectory(t_s, poly(t_s, 0)[:, None], poly(t_s, 1)[:, None],
                                              poly(t_s, 2)[:, None], times)
    assert np.allclose(pos[:, 0], poly(times, 0), atol=1e-11)
    assert np.allclose(vel[:, 0], poly(times, 1), atol=1e-10)
    assert np.allclose(acc[:, 0], poly(times, 2), atol=1e-9)


def test_waypoint_accelerations_from_held_commands() -> None:
    a = np.array([[1.0], [3.0], [5.0], [0.0]])
    assert np.allclose(waypoint_accelerations(a, "zoh")[:, 0], [1.0, 2.0, 4.0, 5.0])
    assert np.allclose(waypoint_accelerations(a, "point"), a)
    with pytest.raises(ValueError):
        waypoint_accelerations(a, "cubic")


def test_without_accelerations_the_arm_follows_the_held_acceleration_motion_exactly() -> None:
    # mmplan's answer sends positions and velocities: the controller's cubic through them is
    # the plan's own motion (accelerations held per interval); the quintic through the
    # intervals' mean accelerations ("zoh") is not.
    rng = np.random.default_rng(3)
    t_s = np.cumsum(np.r_[0.0, rng.uniform(0.1, 0.3, 12)])
    qdd = rng.normal(0.0, 2.0, (12, 6))
    q, qd = np.zeros((13, 6)), np.zeros((13, 6))
    for k, h in enumerate(np.diff(t_s)):
        q[k + 1] = q[k] + qd[k] * h + 0.5 * qdd[k] * h * h
        qd[k + 1] = qd[k] + qdd[k] * h
    kin = load_robot("ur5e_mir100")
    problem = PlanningProblem(t_s=t_s, positions_world_m=np.array(
        [kin.ee_world(qk, np.zeros(3))[0] for qk in q]))
    rows = np.vstack([qdd, qdd[-1:]])
    base = (np.zeros((13, 3)), np.zeros((13, 2)))
    cubic = replay(problem, t_s, q, qd, rows, *base, accel="none")
    quintic = replay(problem, t_s, q, qd, rows, *base, accel="zoh")
    k = np.clip(np.searchsorted(t_s, cubic.t_s, side="right") - 1, 0, 11)
    s = (cubic.t_s - t_s[k])[:, None]
    own = q[k] + qd[k] * s + 0.5 * qdd[k] * s * s
    assert cubic.t_s.size > 1000
    assert np.max(np.abs(cubic.q_rad - own)) < 1e-12
    assert np.max(np.abs(quintic.q_rad - own)) > 1e-4


def _driving_plan() -> tuple[PlanningProblem, dict[str, np.ndarray], np.ndarray]:
    """A plan whose joints hold still while the base drives a constant arc."""
    kin = load_robot("ur5e_mir100")
    q = np.array([math.pi / 2, -2.0, 1.6, 0.4, math.pi / 2, 0.0])
    v, w, T = 0.3, 0.1, 4.0
    t_s = np.linspace(0.0, T, 21)
    poses = np.array([unicycle_step(np.zeros(3), v, w, t) for t in t_s])
    ee = [kin.ee_world(q, b) for b in poses]
    problem = PlanningProblem(t_s=t_s, positions_world_m=np.array([e[0] for e in ee]),
                              orientations_xyzw=matrix_to_quat_xyzw(np.array([e[1] for e in ee])))
    n = t_s.size
    plan = {"t_s": t_s, "q": np.repeat(q[None], n, 0), "qdot": np.zeros((n, 6)),
            "qddot": np.zeros((n, 6)), "base_pose": poses,
            "base_cmd": np.repeat([[v, w]], n, 0)}
    times = np.arange(int(T * 500) + 1) / 500.0
    exact = np.array([kin.ee_world(q, unicycle_step(np.zeros(3), v, w, t))[0] for t in times])
    return problem, plan, exact


def test_replay_of_a_consistent_plan_has_no_error() -> None:
    problem, plan, exact = _driving_plan()
    ex = replay(problem, plan["t_s"], plan["q"], plan["qdot"], plan["qddot"],
                plan["base_pose"], plan["base_cmd"], reference_positions=exact)
    assert ex.t_s.size == exact.shape[0]
    assert max(ex.max_m) < 1e-9
    assert ex.orientation_error_max_deg < 1e-3
    # against the interpolated samples the error is the spline's, far below a millimetre
    ex2 = replay(problem, plan["t_s"], plan["q"], plan["qdot"], plan["qddot"],
                 plan["base_pose"], plan["base_cmd"])
    assert 0 < max(ex2.max_m) < 1e-5


def test_replay_sees_a_wrong_command() -> None:
    problem, plan, exact = _driving_plan()
    cmd = plan["base_cmd"].copy()
    cmd[:, 0] *= 1.01  # 1 % too fast: 1.2 cm ahead after 4 s
    ex = replay(problem, plan["t_s"], plan["q"], plan["qdot"], plan["qddot"],
                plan["base_pose"], cmd, reference_positions=exact)
    assert 0.011 < ex.norm_max_m < 0.013
    assert ex.mean_m[2] < 1e-9  # the base moves in the floor plane only
