"""The guess's reversals under a fixed tool rotation (issue 15's long printing job): the base
changes sides of the path as a turn the arm follows, not in one sample (solver/guess.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robots.frames import laps, matrix_to_quat_xyzw
from robots.model import load_robot
from solver.clearance import clearance_model, measured_key, worst_shortfall_m
from solver.guess import _eased_reversals, _seed_along, initial_guess
from solver.problem import Collision, OrientationMode, PlanningProblem
from solver.result import Strategy
from solver.trajectories import horizontal_circle

# Before: heading 1.3 rad and the base 0.44 m in one 0.5 s sample (collision off); with
# collision on shoulder_pan 2.4 rad and wrist_3 2.8 rad (an IK branch change), and the
# nominal posture 67 mm into the top module. After: 0.15 rad, 0.08 m, 0.15 rad.
HEADING_RATE_MAX_RAD_S = 0.5
BASE_SPEED_MAX_M_S = 0.3
JOINT_RATE_MAX_RAD_S = 0.5


def _long_job(n_samples: int, collision: bool) -> PlanningProblem:
    """bench.long_jobs' job: a cyclic 1.5 m circle at 0.8 m over 600 s, tool down with one
    fixed rotation."""
    t, p, o = horizontal_circle(center_m=(0.0, 0.0, 0.8), radius_m=1.5, duration_s=600.0,
                                n_samples=n_samples)
    return PlanningProblem(t, p, o, robot=load_robot("ur5e_mir100"), cyclic=True,
                           orientation=OrientationMode.FULL,
                           collision=Collision(enabled=collision))


@pytest.mark.parametrize("collision", [False, True])
def test_a_fixed_rotation_circle_is_guessed_as_turns_without_steps(collision: bool) -> None:
    problem = _long_job(1200, collision)
    g = initial_guess(problem, Strategy.FOLLOW)
    n = problem.robot.n_joints
    h = np.diff(problem.t_s)
    q, base = g.X[:, :n], g.X[:, -3:]
    assert g.winding == 0 and laps(base[:, 2]) == 0
    # Two reversals a lap, each the heading turning by about pi (not a step of it).
    assert np.ptp(base[:, 2]) > 0.8 * np.pi
    assert np.max(np.abs(np.diff(base[:, 2])) / h) < HEADING_RATE_MAX_RAD_S
    assert np.max(np.linalg.norm(np.diff(base[:, :2], axis=0), axis=1) / h) < BASE_SPEED_MAX_M_S
    assert np.max(np.abs(np.diff(q, axis=0)) / h[:, None]) < JOINT_RATE_MAX_RAD_S
    assert np.max(g.ik_error_m) < 2e-3
    if collision:  # clear of the robot's own body (the top module) at every sample
        model = clearance_model(problem.robot, measured_key(problem))
        assert worst_shortfall_m(model, problem, g.X) == 0.0


def _sawtooth(t: np.ndarray, period_s: float) -> np.ndarray:
    """A heading rising pi over each half period and stepping back by pi in one sample."""
    return np.pi * ((t / (0.5 * period_s)) % 1.0)


@pytest.mark.parametrize("cyclic", [False, True])
def test_eased_reversals_keep_each_step_and_spread_it_at_the_turn_rate(cyclic: bool) -> None:
    t = np.linspace(0.0, 100.0, 1001)
    theta = _sawtooth(t + 40.0, 100.0)  # steps at t = 10 and 60
    out = _eased_reversals(theta, t, cyclic, rate_rad_s=0.2)
    steps = np.diff(out) / np.diff(t)
    # Every step gone, the turn at pi/2 times the mean rate at its peak (a half cosine).
    assert np.max(np.abs(steps)) < 0.2 * np.pi / 2 + np.pi / 50 + 1e-9
    assert out[-1] - out[0] == pytest.approx(theta[-1] - theta[0], abs=1e-9)
    d = (t - 10.0) % 50.0
    far = np.minimum(d, 50.0 - d) > 8.0  # outside both turns' windows (15.7 s wide)
    np.testing.assert_allclose(np.diff(out)[far[:-1] & far[1:]],
                               np.diff(theta)[far[:-1] & far[1:]], atol=1e-12)


def test_a_reversal_near_a_cyclic_paths_end_turns_across_the_wrap() -> None:
    t = np.linspace(0.0, 100.0, 1001)
    theta = _sawtooth(t + 2.0, 100.0)  # steps at t = 48 and 98, the latter's turn wraps
    out = _eased_reversals(theta, t, True, rate_rad_s=0.2)
    assert out[-1] - out[0] == pytest.approx(theta[-1] - theta[0], abs=1e-9)
    # Across the wrap (the last sample repeats the first) the turn goes on without a step.
    wrap_step = (out[1] - out[0]) - (out[-1] - out[-2])
    assert abs(wrap_step) < 1e-3
    assert np.max(np.abs(np.diff(out))) < 0.05


def test_reversals_near_both_ends_of_a_cyclic_path_do_not_overlap_across_the_wrap() -> None:
    # reversals at 0.5, 5 and 9.5 s of a 10 s loop: the first and the last are 1 s apart
    # across the wrap, so each of their turns is at most 0.5 s wide (the middle one 2.25 s)
    t = np.linspace(0.0, 10.0, 2001)
    t_jump = np.array([0.5, 5.0, 9.5])
    theta = 0.1 * t - np.pi * np.searchsorted(t_jump, t)
    out = _eased_reversals(theta, t, True, rate_rad_s=0.2)
    assert out[-1] - out[0] == pytest.approx(theta[-1] - theta[0], abs=1e-9)
    d = np.abs((t[:, None] - t_jump[None, :] + 5.0) % 10.0 - 5.0)
    far = (d[:, [0, 2]].min(axis=1) > 0.3) & (d[:, 1] > 1.2)
    np.testing.assert_allclose(np.diff(out)[far[:-1] & far[1:]],
                               np.diff(theta)[far[:-1] & far[1:]], atol=1e-12)


def test_a_reversal_next_to_an_open_paths_start_keeps_its_size() -> None:
    t = np.linspace(0.0, 100.0, 1001)
    theta = np.where(t < 1.05, 0.0, -np.pi) + 0.01 * t  # the step in the 11th interval
    out = _eased_reversals(theta, t, False, rate_rad_s=0.2)
    assert out[0] == theta[0]
    np.testing.assert_allclose(out[t > 2.2], theta[t > 2.2], atol=1e-12)


def test_a_seed_is_turned_along_the_path_only_where_the_wrist_must_turn_far() -> None:
    problem = _long_job(201, False)
    seed = problem.robot.spec.q_nominal_rad
    still = _seed_along(problem, np.zeros(201), seed)  # the base never turns: seed as given
    np.testing.assert_array_equal(still, np.tile(seed, (201, 1)))
    phi = np.linspace(0.0, np.pi, 201)  # the base turns by pi under the fixed tool
    turned = _seed_along(problem, phi, seed)
    np.testing.assert_array_equal(turned[:, :-1], np.tile(seed[:-1], (201, 1)))
    assert abs(abs(turned[-1, -1] - turned[0, -1]) - np.pi) < 1e-6
    assert np.max(np.abs(np.diff(turned[:, -1]))) < 0.02
    # A tool that turns with the base (no turn relative to it; a whole turn, the path
    # cyclic): the seed as given.
    phi = np.linspace(0.0, 2.0 * np.pi, 201)
    c, s = np.cos(phi), np.sin(phi)
    Rz = np.zeros((201, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    R = Rz @ problem.target_rotations()[0]
    with_base = dataclasses.replace(problem, orientations_xyzw=np.array(
        [matrix_to_quat_xyzw(Rk) for Rk in R]))
    np.testing.assert_array_equal(_seed_along(with_base, phi, seed), still)
