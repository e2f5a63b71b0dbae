"""The planner core on the seed's trajectories and on the harder cases the issue names."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from evaluation.controller import acceleration_sign_flip_run, replay_controllers
from evaluation.generate import Case
from evaluation.recheck import plan_violations
from evaluation.report import plan_motion, sampled_reference
from robots.model import load_robot
from solver import (
    Boundary,
    FixedStart,
    OrientationMode,
    PlanningProblem,
    ProblemError,
    Status,
    Tracking,
    TrackingMode,
    Weights,
    plan,
)
from solver.budget import StopCallback
from solver.coarse import coarse_indices, from_coarse_plan
from solver.guess import guess_strategies, initial_guess
from solver.metrics import ee_poses_world, shoulder_distances_m
from solver.problem import (
    SHOULDER_MARGIN_M,
    SINGULARITY_MARGIN,
    Collision,
    Environment,
    Obstacle,
    ObstacleShape,
    rotation_angle_deg,
)
from solver.result import Strategy
from solver.solve import (
    KNOTS_ADOPTED,
    KNOTS_FAILED,
    MARGINS_ADOPTED,
    MARGINS_FAILED,
    SHOULDER_TOO,
    Planner,
    _knot_times,
    _row_samples,
    _stretches,
)
from solver.trajectories import SEED_TRAJECTORIES, ellipse, horizontal_circle, line, triangle
from solver.transcription import StructureKey, Transcription, command_step_bounds
from solver.tuning import TUNING, Repair


@pytest.fixture(scope="module", params=sorted(SEED_TRAJECTORIES))
def seed_plan(request: pytest.FixtureRequest):
    t, p, o = SEED_TRAJECTORIES[request.param]()
    problem = PlanningProblem(t, p, o, cyclic=True)
    return request.param, problem, plan(problem)


def test_seed_trajectory_plans_exactly_and_cyclically(seed_plan) -> None:
    name, problem, r = seed_plan
    assert r.success, f"{name}: {r.message}"
    assert r.status is Status.SOLVED
    assert plan_violations(r.problem, r) == []  # its samples, with any it inserted
    assert r.metrics is not None
    assert r.metrics.position_error_norm_max_m <= 1e-3 * (1 + 1e-4)
    assert r.metrics.orientation_error_max_deg <= 0.5 * (1 + 1e-4)
    assert r.metrics.cyclic_residual is not None and r.metrics.cyclic_residual <= 1e-6
    assert r.metrics.max_lateral_velocity_m_s < 1e-6


def test_seed_plan_beats_the_seed_planned_errors_and_keeps_the_tool_orientation(seed_plan
                                                                              ) -> None:
    name, _, r = seed_plan
    seed_max_m = {"ellipse": 0.3e-3, "infinity": 20.9e-3, "triangle": 35.5e-3}[name]
    assert r.metrics.position_error_norm_max_m <= max(seed_max_m, 1e-3)
    assert r.metrics.orientation_error_max_deg < 17.0 / 10


def test_seed_plan_result_rows_follow_the_zero_order_hold_contract(seed_plan) -> None:
    _, problem, r = seed_plan
    n = r.problem.t_s.size  # the request's samples and any it inserted (the triangle's)
    assert n >= problem.t_s.size and r.t_s.size == n
    for arr, cols in ((r.q_rad, 6), (r.qdot_rad_s, 6), (r.qddot_rad_s2, 6),
                      (r.base_pose_world, 3), (r.base_cmd, 2), (r.ee_position_world_m, 3),
                      (r.ee_orientation_xyzw, 4)):
        assert arr.shape == (n, cols)
    # Cyclic: the command after the last sample is the first one (replay lap after lap).
    assert np.array_equal(r.base_cmd[-1], r.base_cmd[0])
    assert np.allclose(np.linalg.norm(r.ee_orientation_xyzw, axis=1), 1.0)
    assert r.joint_names[0] == "shoulder_pan_joint"


def _samples_on_a_joint_bound(problem: PlanningProblem, q_rad: np.ndarray,
                              within_rad: float = 1e-3) -> int:
    """Samples where some joint is within ``within_rad`` of its position limit."""
    lo, hi = np.asarray(problem.limits.q_min_rad), np.asarray(problem.limits.q_max_rad)
    return int(np.sum(np.any((q_rad - lo < within_rad) | (hi - q_rad < within_rad), axis=1)))


def test_the_seed_plans_do_not_park_a_joint_on_its_bound_with_the_urs_own_limits(
        seed_plan) -> None:
    # The UR5e's own ranges (+-2 pi, the elbow +-pi) are the default: a wrist that must turn
    # on keeps turning. Under the thesis' +-pi the infinity symbol's plan rides a bound for 60
    # samples (below), so this can fail.
    name, problem, result = seed_plan
    assert np.allclose(np.abs(problem.limits.q_max_rad), [2 * np.pi] * 2 + [np.pi]
                       + [2 * np.pi] * 3)
    assert _samples_on_a_joint_bound(problem, result.trajectory.q_rad) == 0


def test_under_the_thesis_limits_the_infinity_plan_parks_a_joint_on_its_bound() -> None:
    t, p, o = SEED_TRAJECTORIES["infinity"]()
    lim = load_robot("ur5e_mir100").limits.override(q_min_rad=-math.pi, q_max_rad=math.pi)
    problem = PlanningProblem(t, p, o, cyclic=True, limits=lim)
    r = plan(problem)
    assert r.success, r.message
    assert _samples_on_a_joint_bound(problem, r.trajectory.q_rad) >= 10


def test_line_at_45_degrees_to_a_fixed_start_heading_turns_the_base() -> None:
    d = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0])
    a = np.array([-0.3, 0.55, 1.2])
    t, p, o = line(tuple(a), tuple(a + 2.5 * d), 20.0, 101)
    problem = PlanningProblem(t, p, o, start=FixedStart(base_pose_world=(0.0, 0.0, 0.0)))
    r = plan(problem)
    assert r.success, r.message
    assert plan_violations(problem, r) == []
    # The base drives (the line is 2.5 m, beyond the arm's reach) and turns off its start.
    assert r.metrics.base_path_length_m > 1.0
    assert np.max(np.abs(r.base_pose_world[:, 2])) > 0.2


def test_horizontal_circle_in_tool_axis_mode_holds_every_constraint() -> None:
    t, p, o = horizontal_circle(center_m=(0.0, 0.0, 0.5), radius_m=0.8)
    problem = PlanningProblem(t, p, o, orientation=OrientationMode.TOOL_AXIS, cyclic=True)
    r = plan(problem)
    assert r.success, r.message
    assert plan_violations(problem, r) == []


def test_tool_axis_plans_try_the_requests_own_tool_turn_last() -> None:
    t, p, o = horizontal_circle(center_m=(0.0, 0.0, 0.5), radius_m=0.8)
    problem = PlanningProblem(t, p, o, orientation=OrientationMode.TOOL_AXIS, cyclic=True)
    assert guess_strategies(problem)[-1] == "follow_tool_yaw"
    R_ref = problem.target_rotations()

    def worst_deg(strategy: str, mode: OrientationMode) -> float:
        g = initial_guess(problem, strategy)
        _, R = ee_poses_world(problem.robot, g.X[:, :6], g.X[:, 12:])
        return max(rotation_angle_deg(a, b, mode) for a, b in zip(R_ref, R, strict=True))

    # both guesses point the tool axis; only the last one also keeps the quaternions' turn
    assert worst_deg("follow", OrientationMode.TOOL_AXIS) < 0.5
    assert worst_deg("follow_tool_yaw", OrientationMode.TOOL_AXIS) < 0.5
    assert worst_deg("follow_tool_yaw", OrientationMode.FULL) < 1.0
    assert problem.orientation is OrientationMode.TOOL_AXIS  # the request itself is untouched


def test_raising_the_base_weight_shortens_the_base_path() -> None:
    t, p, o = ellipse()
    lengths = []
    for w2 in (0.1, 1.0, 10.0, 100.0):
        problem = PlanningProblem(t, p, o, cyclic=True, weights=Weights(base_motion=w2),
                                  tracking=Tracking(mode=TrackingMode.WEIGHTED))
        r = plan(problem)
        assert r.success, r.message
        lengths.append(r.metrics.base_path_length_m)
    assert all(a > b for a, b in zip(lengths, lengths[1:], strict=False)), lengths
    assert lengths[0] > 2 * lengths[-1]


def test_a_target_4m_above_the_floor_fails_naming_the_unreachable_time_stamps() -> None:
    t, p, o = ellipse()
    p = p.copy()
    p[40:43, 2] = 4.0
    r = plan(PlanningProblem(t, p, o))
    assert not r.success
    assert r.status is Status.UNREACHABLE
    (diag,) = r.diagnostics
    assert diag.kind == "unreachable"
    assert diag.t_s == pytest.approx(list(t[40:43]))
    assert f"{t[40]:.3f}" in r.message


def test_non_cyclic_plan_starts_and_ends_at_rest() -> None:
    t, p, o = line((0.3, 0.6, 1.1), (0.9, 0.6, 1.3), 8.0, 41)
    problem = PlanningProblem(t, p, o)
    r = plan(problem)
    assert r.success, r.message
    assert plan_violations(problem, r) == []
    assert np.all(r.qdot_rad_s[[0, -1]] == 0.0)
    assert np.all(r.base_cmd[[0, -2, -1]] == 0.0)


def test_free_boundary_lets_the_plan_start_moving() -> None:
    t, p, o = line((0.3, 0.6, 1.1), (0.9, 0.6, 1.3), 8.0, 41)
    p = p + np.outer(t, [0.05, 0, 0])  # already moving at t = 0
    problem = PlanningProblem(t, p, o, boundary=Boundary.FREE)
    r = plan(problem)
    assert r.success, r.message
    assert plan_violations(problem, r) == []
    assert np.max(np.abs(r.qdot_rad_s[0])) > 1e-3 or abs(r.base_cmd[0, 0]) > 1e-3


def test_fixed_start_joints_are_held() -> None:
    t, p, o = ellipse(n_samples=61)
    first = plan(PlanningProblem(t, p, o, cyclic=True))
    q0 = tuple(first.q_rad[0] + 0.0)
    base0 = tuple(first.base_pose_world[0])
    problem = PlanningProblem(t, p, o, start=FixedStart(base_pose_world=base0, q_rad=q0))
    r = plan(problem)
    assert r.success, r.message
    assert plan_violations(problem, r) == []


def test_initial_guesses_and_the_ik_repair_leave_the_request_untouched() -> None:
    # The IK evaluates on its own numpy buffers; a view of the request's arrays among them
    # once wrote targets into the request (robustness: 11 cases failed before this).
    from solver.guess import _sequential_ik

    t, p, o = line((0.6, 0.4, 1.2), (1.4, 0.9, 1.5), 4.0, 41)  # open: first != last sample
    problem = PlanningProblem(t, p, o)
    positions, orientations = p.copy(), problem.orientations_xyzw.copy()
    guess = None
    for strategy in guess_strategies(problem):
        guess = initial_guess(problem, strategy)
    assert guess is not None
    Z = np.hstack([guess.X[:, 12:15], guess.X[:, :6]])
    Z_repaired, err = _sequential_ik(problem, Z, np.zeros(Z.shape, dtype=bool), math.inf)
    assert np.array_equal(problem.positions_world_m, positions)
    assert np.array_equal(problem.orientations_xyzw, orientations)
    # and the repair still solves the IK from the last guess' poses
    assert float(np.max(err)) < 1e-2


def test_a_repeated_structure_reuses_the_built_nlp_and_a_warm_start_saves_iterations() -> None:
    planner = Planner()
    t, p, o = ellipse(n_samples=81)
    cold = planner.plan(PlanningProblem(t, p, o, cyclic=True))
    assert cold.success and cold.build_time_s > 0
    moved = PlanningProblem(t, p + np.array([0.02, 0.0, 0.0]), o, cyclic=True)
    again = planner.plan(moved)
    assert again.success and again.build_time_s == 0.0
    warm = planner.plan(moved, warm_start=cold)
    assert warm.success, warm.message
    assert warm.warm_started and "warm-started" in warm.message
    assert not again.warm_started
    assert warm.iterations < again.iterations
    assert plan_violations(moved, warm) == []


def test_each_attempt_says_how_much_of_its_time_ipopt_took() -> None:
    t, p, o = ellipse(n_samples=81)
    r = Planner().plan(PlanningProblem(t, p, o, cyclic=True))
    assert r.success and r.attempts
    for a in r.attempts:
        assert 0.0 < a.ipopt_s < a.seconds  # the guess and the result's checks are outside
        assert a.as_dict()["ipopt_s"] == a.ipopt_s
    assert sum(a.ipopt_s for a in r.attempts) < r.solve_time_s


def test_a_warm_start_that_fails_falls_back_to_a_cold_plan_and_says_so() -> None:
    planner = Planner()
    t, p, o = ellipse(n_samples=81)
    cold = planner.plan(PlanningProblem(t, p, o, cyclic=True))
    # Another path of the same shape, and too few iterations for the warm start to finish.
    far = PlanningProblem(t, p + np.array([0.3, -0.2, 0.1]), o, cyclic=True, max_iterations=2)
    result = planner.plan(far, warm_start=cold)
    assert not result.warm_started
    assert "the warm start ended max_iterations: planned cold" in result.message


def test_short_trajectories_are_planned_directly_long_ones_coarse_first() -> None:
    t, p, o = ellipse()  # the seed's 100 samples
    assert coarse_indices(PlanningProblem(t, p, o, cyclic=True), TUNING.refine) is None
    t, p, o = ellipse(n_samples=1201)
    idx = coarse_indices(PlanningProblem(t, p, o, cyclic=True), TUNING.refine)
    assert idx is not None and idx[0] == 0 and idx[-1] == 1200
    assert 250 <= idx.size <= 650  # every 2nd to 4th sample
    assert np.max(np.diff(t[idx])) <= TUNING.refine.max_step_s + 1e-9


def test_a_coarse_plan_resampled_meets_the_fine_grid_at_every_coarse_state() -> None:
    t, p, o = ellipse(n_samples=301)
    problem = PlanningProblem(t, p, o, cyclic=True)
    idx = coarse_indices(problem, TUNING.refine)
    assert idx is not None
    coarse = dataclasses.replace(problem, t_s=t[idx], positions_world_m=p[idx],
                                 orientations_xyzw=o[idx])
    rc = plan(coarse)
    assert rc.success, rc.message
    g = from_coarse_plan(problem, idx, rc.q_rad, rc.qdot_rad_s, rc.base_pose_world,
                         rc.qddot_rad_s2, rc.base_cmd, 0)
    assert g.X.shape == (301, 15) and g.U.shape == (300, 8)
    # exact ZOH steps through the coarse plan: its states come back at its samples
    np.testing.assert_allclose(g.X[idx, :6], rc.q_rad, atol=1e-6)
    np.testing.assert_allclose(g.X[idx, 12:], rc.base_pose_world, atol=1e-6)
    # and between them the tool stays near the reference (the fine solve's start)
    assert np.max(g.ik_error_m[idx]) < 1.5e-3
    assert np.max(g.ik_error_m) < 0.01


def test_a_long_trajectory_planned_coarse_to_fine_holds_every_constraint() -> None:
    t, p, o = ellipse(n_samples=401)
    problem = PlanningProblem(t, p, o, cyclic=True)
    r = Planner().plan(problem)
    assert r.success, r.message
    assert "refined from a plan of 101 samples" in r.message
    assert plan_violations(problem, r) == []
    assert r.metrics is not None and r.metrics.cyclic_residual <= 1e-6


def test_broken_rows_are_covered_by_padded_rounded_stretches_merged_where_they_touch() -> None:
    repair = Repair(pad_samples=20, round_to=32, max_share=0.25)
    # rows of samples 100..101 and 105..106: padded to 80..126, rounded up to 64 samples
    assert _stretches(np.array([100, 105]), np.array([101, 106]), 11999, repair) == [(80, 143)]
    # near the start: clamped at sample 0; two padded ranges 32 samples apart stay apart
    assert _stretches(np.array([5, 60]), np.array([6, 61]), 11999, repair) == [(0, 31),
                                                                               (40, 103)]
    # at the end: shifted left to keep its rounded size
    assert _stretches(np.array([11995]), np.array([11999]), 11999, repair) == [(11968, 11999)]
    # padded 80..120 and 140..180, rounded to 80..143 and 140..203: they overlap, one
    # stretch 80..203, rounded again to 128 samples (stretches share built NLPs by size)
    assert _stretches(np.array([100, 160]), np.array([100, 160]), 11999, repair) == [(80, 207)]
    # rows all along the path: more than a quarter of it, planned in full instead
    every = np.arange(0, 12000, 100)
    assert _stretches(every, every + 1, 11999, repair) is None


def test_every_row_but_a_cyclic_wrap_is_tied_to_the_samples_it_spans() -> None:
    t, p, o = ellipse(n_samples=12)
    problem = PlanningProblem(t, p, o, cyclic=True, environment=Environment(obstacles=(
        Obstacle(ObstacleShape.SPHERE, (0.0, -1.0, 1.0), radius_m=0.2),)))
    tr = Transcription(StructureKey.of(problem), problem.robot)
    first, last = _row_samples(tr)
    wrap = np.concatenate([tr.g_cyc, tr.g_acc_wrap])
    assert np.all(first[wrap] == -1)
    rest = np.setdiff1d(np.arange(tr.n_g), wrap)
    assert np.all(first[rest] >= 0) and np.all(last[rest] <= tr.N)
    assert np.all(first[tr.g_dyn[4]] == 4) and np.all(last[tr.g_dyn[4]] == 5)
    assert np.all(first[tr.g_clr[7]] == 7) and np.all(last[tr.g_clr[7]] == 7)
    assert np.all(first[tr.g_acc[2]] == 2) and np.all(last[tr.g_acc[2]] == 4)
    # a second plan's shoulder rows, one per node
    sh = Transcription(dataclasses.replace(StructureKey.of(problem), shoulder_rows=True),
                       problem.robot)
    first, last = _row_samples(sh)
    assert np.all(first[sh.g_sh] == np.arange(sh.N + 1)) and np.all(last[sh.g_sh] == first[
        sh.g_sh])
    assert np.all(first[np.setdiff1d(np.arange(sh.n_g), np.r_[sh.g_cyc, sh.g_acc_wrap])] >= 0)


def test_a_slow_long_path_is_refined_only_where_its_coarse_plan_falls_short(
        monkeypatch) -> None:
    # A ten-minute circle at 4 Hz, tool down: its plan of every third sample, resampled,
    # breaks the full grid's tracking rows only round the base's two reversals. Those
    # stretches are planned again and the rest kept: every constraint holds, and the cost
    # is within 2 % of the full refinement's (0.3633 against 0.3603, 2.7 s against 4.6 s).
    t, p, o = horizontal_circle(center_m=(0.0, 0.0, 0.8), radius_m=1.5, duration_s=600.0,
                                n_samples=2400)
    problem = PlanningProblem(t, p, o, cyclic=True, collision=Collision(enabled=False))
    hold_margins, second_plan_from = Planner._hold_margins, []

    def recorded(self, run, result):  # the returned plan's start, for a second plan
        second_plan_from.append(run.started.get(id(result)))
        return hold_margins(self, run, result)

    monkeypatch.setattr(Planner, "_hold_margins", recorded)
    r = Planner().plan(problem)
    assert second_plan_from[-1] is not None
    assert r.success, r.message
    assert plan_violations(problem, r) == []
    stretches = [a for a in r.attempts if a.strategy is Strategy.COARSE_REPAIR]
    assert stretches and sum(a.n_samples for a in stretches) < 0.25 * t.size
    assert "refined only at t = " in r.message
    full = Planner(tuning=dataclasses.replace(TUNING, repair=dataclasses.replace(
        TUNING.repair, max_share=0.0))).plan(problem)
    assert full.success and Strategy.COARSE_REPAIR not in {a.strategy for a in full.attempts}
    assert r.objective <= 1.02 * full.objective
    # Its multipliers are not the full grid's: a re-plan from it goes cold and says so.
    assert r.warm_start is not None and not r.warm_start.multipliers
    again = Planner().plan(problem, warm_start=r)
    assert again.success and not again.warm_started
    assert "has no multipliers of its full grid: planned cold" in again.message
    # Open, from rest to rest: its first and last samples' rows break too, and the stretches
    # at the path's ends leave their arm accelerations free to mend them.
    rest = Planner().plan(dataclasses.replace(problem, cyclic=False))
    assert rest.success, rest.message
    assert "refined only at t = 0.00 .. " in rest.message
    assert plan_violations(dataclasses.replace(problem, cyclic=False), rest) == []


def _saved_case(name: str) -> PlanningProblem:
    """A robustness case saved under bench/cases, as the benchmark planned it when it was
    saved: 60 s budget, the thesis' +-pi joint ranges, no collision rows, no bound on the
    base command steps and no singularity term. They pin the last resorts; with today's
    defaults (the UR's +-2 pi) case 132 plans directly, 088 too (290 iterations, with the
    singularity term), and collision-aware robustness is bench/ROBUSTNESS.md's."""
    case = Case.load(Path(__file__).parents[2] / "bench" / "cases" / f"{name}.json")
    lim = load_robot("ur5e_mir100").limits
    thesis = lim.override(q_min_rad=-math.pi, q_max_rad=math.pi,
                          base_ramp_error_m=float("inf"))
    return case.problem(max_solve_time_s=60.0, collision=Collision(enabled=False),
                        limits=thesis, weights=Weights(singularity=0.0))


def test_a_short_path_whose_cold_guesses_all_fail_is_planned_coarse_to_fine_at_last(
        monkeypatch) -> None:
    # robustness case 088: a full-orientation floor polygon whose tool yaw turns at the
    # corners; its cold guesses ended infeasible, a plan from every other sample solved. How
    # its guesses end is at the mercy of rounding (since the guess's IK runs in machine code,
    # the follow guess solves it in 327 iterations): here they are made to fail (3
    # iterations each at the full 154 samples, the coarse level's own as they come).
    problem = _saved_case("088-floor_polygon")
    assert coarse_indices(problem, TUNING.refine) is None  # too short for the usual coarse-to-fine
    idx = coarse_indices(problem, TUNING.last_resort)
    assert idx is not None and idx.size == 78
    solve_once = Planner._solve
    cold = {Strategy.FOLLOW, Strategy.LINE, Strategy.PARK, Strategy.FOLLOW_TOOL_YAW}

    def failing(self, run, built, start, strategy, max_iterations=None, time_s=None, **kw):
        if strategy in cold and run.problem.n_intervals == problem.n_intervals:
            max_iterations = 3
        return solve_once(self, run, built, start, strategy, max_iterations, time_s, **kw)

    monkeypatch.setattr(Planner, "_solve", failing)
    r = Planner().plan(problem)
    assert r.success, r.message
    assert "refined from a plan of 78 samples" in r.message
    assert "after the initial guesses failed" in r.message
    assert plan_violations(problem, r) == []


def test_a_path_the_singularity_term_stalls_is_planned_without_it_and_says_so(
        monkeypatch) -> None:
    # Robustness case 081 (a wall raster) was such a path until the elbow's margin bounds
    # (1043 iterations, the term's solves all spent); it now plans with the term (225). The
    # stall is made here: every solve with the term gets 3 iterations, the resort's its own.
    solve_once = Planner._solve

    def stalled(self, run, built, start, strategy, max_iterations=None, time_s=None, **kw):
        if run.problem.weights.singularity > 0:
            max_iterations = 3
        return solve_once(self, run, built, start, strategy, max_iterations, time_s, **kw)

    monkeypatch.setattr(Planner, "_solve", stalled)
    t, p, o = triangle()
    problem = PlanningProblem(t, p, o, cyclic=True)
    r = Planner().plan(problem)
    assert r.success, r.message
    assert "planned without the singularity term" in r.message
    strategies = [a.strategy for a in r.attempts]
    last = max(i for i, s in enumerate(strategies)
               if s is Strategy.LAST_RESORT_NO_SINGULARITY)
    assert r.attempts[last].status.value.startswith("solved")
    assert all(not a.status.value.startswith("solved") for a in r.attempts[:last]
               if a.strategy is not Strategy.LAST_RESORT_NO_SINGULARITY)
    assert set(strategies[last + 1:]) <= {Strategy.BETWEEN_SAMPLES, Strategy.KNOTS}
    assert plan_violations(problem, r) == []
    # Without the term the triangle's wrist comes down to its singularity, and says so.
    assert "near_wrist_singularity" in {d.kind for d in r.diagnostics}


@pytest.mark.parametrize("spread", [True, False], ids=["spread", "not-spread"])
def test_a_path_the_ramp_bound_stalls_is_planned_free_then_spread_onto_knots_within_it(
        monkeypatch, spread: bool) -> None:
    # Robustness case 052 (a fixed start across a floor polygon on 0.59 s samples) fails from
    # every guess under the bound of 0.063 m/s a step (about 0.1 m/s^2 there), plans with
    # free steps (up to 0.8 m/s) and then, from that plan, within the bound on 325 free knots
    # beside its steps. The stall is made here: the triangle's base held to 0.02 m/s a step
    # (0.1 mm), every solve under that bound gets 3 iterations (the spread too, or not).
    solve_once = Planner._solve

    def stalled(self, run, built, start, strategy, max_iterations=None, time_s=None, **kw):
        if math.isfinite(run.problem.limits.base_ramp_error_m) and not (
                spread and strategy is Strategy.SPREAD_STEPS):
            max_iterations = 3
        return solve_once(self, run, built, start, strategy, max_iterations, time_s, **kw)

    monkeypatch.setattr(Planner, "_solve", stalled)
    t, p, o = triangle()
    seed = PlanningProblem(t, p, o, cyclic=True)
    problem = dataclasses.replace(seed, limits=dataclasses.replace(
        seed.limits, base_ramp_error_m=1e-4))
    r = Planner().plan(problem)
    assert r.success, r.message
    assert "free of limits.base_ramp_error_m (0.1 mm" in r.message
    ramps = [a for a in r.attempts if a.strategy is Strategy.LAST_RESORT_RAMPS]
    assert ramps and ramps[-1].status.value.startswith("solved")
    assert all(not a.status.value.startswith("solved") for a in r.attempts
               if a.strategy not in (Strategy.LAST_RESORT_RAMPS, Strategy.SPREAD_STEPS,
                                     Strategy.BETWEEN_SAMPLES, Strategy.KNOTS))
    # The re-check's own account: every step beyond the request's bound is advised.
    assert plan_violations(problem, r) == []
    assert r.problem.limits.base_ramp_error_m == 1e-4  # measured by the request's bound
    steps = np.abs(np.diff(r.base_cmd[:-1], axis=0)).max(axis=0)
    advised = [d for d in r.diagnostics if d.kind == "base_ramp_error"]
    if spread:
        assert "within limits.base_ramp_error_m" in r.message
        assert r.problem.knot_mask.sum() > 50 and not advised
        assert np.all(steps <= command_step_bounds(problem) * (1 + 1e-6))
    else:
        assert "beside its base command steps ended" in r.message
        assert not r.problem.knot_mask.any()
        # No second plan under the bound its steps break: none inserts samples or knots.
        assert "free of limits.base_ramp_error_m" in r.message.split("ended")[-1]
        assert not {Strategy.BETWEEN_SAMPLES, Strategy.KNOTS} & {a.strategy for a in r.attempts}
        (advisory,) = advised
        assert advisory.limit == 1e-4 and advisory.value > advisory.limit


def test_a_cyclic_path_whose_guesses_all_fail_is_closed_from_an_open_plan_at_last() -> None:
    # robustness case 132: a wall ellipse 4 m across from a fixed start 0.8 m away; every
    # cyclic guess ends at its iteration budget, the open path solves and its plan closes
    problem = _saved_case("132-wall_ellipse")
    r = Planner().plan(problem)
    assert r.success, r.message
    assert "closed from an open plan" in r.message
    assert plan_violations(problem, r) == []
    assert r.metrics is not None and r.metrics.cyclic_residual <= 1e-6


def test_time_budget_stops_the_solve_and_says_so() -> None:
    t, p, o = ellipse()
    r = plan(PlanningProblem(t, p, o, cyclic=True, max_solve_time_s=0.05))
    assert not r.success
    assert r.status is Status.TIME_LIMIT
    assert "time budget" in r.message
    assert r.solve_time_s < 0.05 * 1.1 + 0.15  # guess and result overhead on top


def test_guesses_cut_off_by_the_time_budget_fail_as_time_limit_not_max_iterations() -> None:
    # Each guess gives way at its own iteration cap (2 here); when the budget then ends the
    # search (cold_stop_share 0: at once), the request's max_iterations bound nothing.
    t, p, o = ellipse()
    problem = PlanningProblem(t, p, o, cyclic=True)
    short = dataclasses.replace(TUNING, first_guess_max_iterations=2,
                                alternative_max_iterations=2, cold_stop_share=0.0)
    r = Planner(tuning=short).plan(problem)
    assert r.status is Status.TIME_LIMIT and not r.success
    assert r.message.startswith(
        f"time budget of {problem.max_solve_time_s:g} s spent before a plan was found")
    assert [a.status for a in r.attempts] == [Status.MAX_ITERATIONS]
    # With the budget left, the same caps are what ended each guess: max_iterations.
    rest = dataclasses.replace(short, cold_stop_share=1.0)
    r = Planner(tuning=rest).plan(dataclasses.replace(problem, weights=dataclasses.replace(
        problem.weights, singularity=0.0)))
    assert r.status is Status.MAX_ITERATIONS and "iteration budget spent" in r.message


def test_a_coarse_plan_cut_off_by_its_time_share_still_seeds_the_full_solve() -> None:
    # With under cold_fallback_min_s of the budget left, a coarse level whose search the
    # budget ended seeds the full solve (the cold guesses at full size would not finish),
    # and the message says the coarse plan was unfinished.
    t, p, o = ellipse(n_samples=401)
    short = dataclasses.replace(TUNING, first_guess_max_iterations=2,
                                alternative_max_iterations=2, cold_stop_share=0.0)
    r = Planner(tuning=short).plan(PlanningProblem(t, p, o, cyclic=True, max_solve_time_s=8.0))
    assert r.success, r.message
    assert "refined from an unfinished (time_limit) plan of 101 samples" in r.message
    assert [a.strategy for a in r.attempts][-1] is Strategy.COARSE_TO_FINE


def test_iteration_budget_says_so() -> None:
    t, p, o = ellipse()
    r = plan(PlanningProblem(t, p, o, cyclic=True, max_iterations=3))
    assert r.status is Status.MAX_ITERATIONS and not r.success
    assert "iteration" in r.message


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"t_s": [0.0, 1.0, 1.0]}, "trajectory.times"),
        ({"t_s": [0.0, float("nan"), 2.0]}, "trajectory.times"),
        ({"positions_world_m": np.zeros((3, 2))}, "trajectory.positions"),
        ({"orientations_xyzw": np.zeros((3, 4))}, "trajectory.orientations"),
        ({"orientation": OrientationMode.FULL, "orientations_xyzw": None}, "orientation"),
        ({"cyclic": True, "positions_world_m": np.array([[0, 0, 1.0], [0.1, 0, 1], [0.5, 0, 1]])},
         "cyclic"),
        ({"weights": Weights(smoothness=-1.0)}, "weights.smoothness"),
        ({"tracking": Tracking(position_tolerance_m=0.0)}, "tracking.position_tolerance_m"),
        ({"start": FixedStart(q_rad=(0.0,) * 5)}, "start.joints"),
    ],
)
def test_invalid_problems_name_the_field(kwargs: dict, field: str) -> None:
    base = {"t_s": [0.0, 1.0, 2.0], "positions_world_m": np.array([[0.5, 0.5, 1.0]] * 3),
            "orientations_xyzw": np.array([[0, 0, 0, 1.0]] * 3)}
    base.update(kwargs)
    with pytest.raises(ProblemError) as err:
        PlanningProblem(**base)
    assert err.value.field == field


def test_quaternions_are_normalised_on_input() -> None:
    problem = PlanningProblem([0.0, 1.0], np.array([[0.5, 0.5, 1.0]] * 2),
                              np.array([[0, 0, 0, 2.0]] * 2))
    assert np.allclose(problem.orientations_xyzw, [[0, 0, 0, 1.0]] * 2)
    assert problem.orientation is OrientationMode.FULL


def test_a_burst_in_the_reference_fails_naming_where_and_the_acceleration() -> None:
    t, p, o = ellipse()
    p = p.copy()
    p[41:60] = p[61:80]  # the tool would jump 0.5 m within one 0.2 s sample
    # Every strategy fails: whichever ends the search (a 20 s budget ended by the budget or
    # by the last resort's iterations, depending on the machine), the diagnostics say why.
    r = plan(PlanningProblem(t, p, o, max_solve_time_s=4.0))
    assert not r.success
    assert r.status in (Status.INFEASIBLE, Status.MAX_ITERATIONS, Status.NUMERICAL_ERROR,
                        Status.TIME_LIMIT)
    kinds = {d.kind for d in r.diagnostics}
    assert "reference_acceleration" in kinds
    assert "position_error" in kinds or "orientation_error" in kinds
    burst = next(d for d in r.diagnostics if d.kind == "reference_acceleration")
    assert all(7.5 < ts < 12.5 for ts in burst.t_s)


def test_a_target_just_above_the_arms_highest_point_is_unreachable() -> None:
    from robots.model import load_robot

    z_hi = load_robot("ur5e_mir100").height_range_m()[1]
    assert 1.9 < z_hi < 2.0  # shoulder at 1.0045 m plus the stretched arm
    t, p, o = ellipse()
    p = p.copy()
    p[10, 2] = z_hi + 0.01  # above every reachable height, yet inside the loose reach sphere
    r = plan(PlanningProblem(t, p, o))
    assert r.status is Status.UNREACHABLE
    assert r.diagnostics[0].t_s == [pytest.approx(t[10])]



def test_a_progress_hook_hears_every_iteration_with_its_violation_and_time_left() -> None:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    seen: list[tuple[int, float, float]] = []
    r = Planner().plan(PlanningProblem(t, p, o, cyclic=True, max_solve_time_s=30.0),
                       progress=lambda k, violation, left: seen.append((k, violation, left)))
    assert r.success, r.message
    assert [k for k, _, _ in seen] == list(range(1, len(seen) + 1))
    assert len(seen) >= r.iterations
    assert seen[-1][1] <= 1e-6 < seen[0][1]  # feasible at the end, not at the start
    assert 0.0 < seen[-1][2] < seen[0][2] <= 30.0


def test_the_stop_callback_reads_the_constraint_values_from_casadis_buffers() -> None:
    # Called as CasADi calls it (raw buffers, see StopCallback.has_eval_buffer): the violation
    # is that of the values given, row by row against both bounds, and the iteration cap stops.
    seen: list[tuple[int, float]] = []
    cb = StopCallback(4, 3, 0)
    cb.arm(10.0, 2, lambda k, violation, left: seen.append((k, violation)),
           np.array([0.0, -1.0, -np.inf]), np.array([1.0, 1.0, 0.5]))
    first = cb.call({"f": 1.0, "g": ca.DM([1.25, 0.0, 0.75])})
    second = cb.call({"f": 1.0, "g": ca.DM([0.5, -1.5, 0.0])})
    assert float(first["ret"]) == 0.0 and float(second["ret"]) == 1.0
    assert cb.reason == "iterations"
    assert seen == [(1, pytest.approx(0.25)), (2, pytest.approx(0.5))]


def _flips(qdd: np.ndarray, floor_rad_s2: float = 0.1) -> int:
    """Sign flips of the held accelerations between successive intervals, over the joints."""
    a = qdd[:-1]
    big = np.abs(a) > floor_rad_s2
    return int(np.sum((a[1:] * a[:-1] < 0) & big[1:] & big[:-1]))


def test_the_triangle_does_not_chatter_and_the_jerk_term_calms_it_further() -> None:
    # The triangle's corners stop the tool; with the default weights (jerk off) its joints
    # flip their accelerations 26 times, in runs of at most 4 intervals (around the corners,
    # not along the sides). The jerk term's own effect, singularity term off: 31 flips
    # without it, 16 at jerk = 0.1 (measured at this commit; with the default singularity
    # weight 26 -> 19, and the wrist then gives up its margin).
    # On the request's samples alone (tracking.between_samples off, no free knots: without
    # the singularity term the runs reach 5), to compare like with like.
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    problem = PlanningProblem(t, p, o, cyclic=True,
                              tracking=Tracking(between_samples="off", knots="off"))
    default = plan(problem)
    assert default.success
    assert acceleration_sign_flip_run(default.trajectory.qddot_rad_s2) <= 6
    no_sing = dataclasses.replace(problem.weights, singularity=0.0)
    plain = plan(dataclasses.replace(problem, weights=no_sing))
    calm = plan(dataclasses.replace(problem, weights=dataclasses.replace(no_sing, jerk=0.1)))
    assert calm.success and plain.success
    assert acceleration_sign_flip_run(plain.trajectory.qddot_rad_s2) <= 6
    assert acceleration_sign_flip_run(calm.trajectory.qddot_rad_s2) <= 6
    assert _flips(calm.trajectory.qddot_rad_s2) <= 0.65 * _flips(plain.trajectory.qddot_rad_s2)


def test_the_triangle_at_the_seeds_tenth_of_a_millimetre_is_calmed_by_free_knots() -> None:
    # At the thesis' 0.1 mm, its positions held at every 0.2 s sample, the triangle's held
    # accelerations flip sign 33 intervals running (tracking.knots off); free knots at those
    # intervals' midpoints damp it (measured: runs of 1, 74 knots, 7.9 -> 5.7 mm between
    # samples, the corners' intervals the worst either way). The samples still hold, the
    # controller's cubic through the returned points is the plan, and a warm re-plan finds
    # the knots again.
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    stiff_tracking = Tracking(position_tolerance_m=1e-4, between_samples="off", knots="off")
    problem = PlanningProblem(t, p, o, cyclic=True, tracking=stiff_tracking)
    stiff = plan(problem)
    knotted = dataclasses.replace(problem, tracking=dataclasses.replace(stiff_tracking,
                                                                        knots="auto"))
    calm = plan(knotted)
    assert stiff.success and calm.success, calm.message
    assert acceleration_sign_flip_run(stiff.trajectory.qddot_rad_s2) >= 20
    assert acceleration_sign_flip_run(calm.trajectory.qddot_rad_s2) <= 3
    planned = calm.problem
    assert planned.knot_mask.sum() >= 50 and KNOTS_ADOPTED in calm.message
    assert plan_violations(problem, calm) == []
    np.testing.assert_allclose(calm.t_s[~planned.inserted_mask], t)
    assert max(calm.metrics.position_error_max_m) <= 1e-4 * (1 + 1e-6)
    assert (calm.metrics.position_error_between_max_m
            < 0.85 * stiff.metrics.position_error_between_max_m)
    replay = replay_controllers(plan_motion(planned, calm), sampled_reference(planned))
    assert replay.plan_vs_cubic_max_rad < 1e-9
    warm = plan(knotted, warm_start=calm)
    assert warm.success and warm.warm_started
    np.testing.assert_array_equal(warm.problem.knot_mask, planned.knot_mask)


def test_free_knots_that_do_not_solve_leave_the_samples_plan_and_say_so() -> None:
    # Without the singularity term the triangle's accelerations flip sign 5 times running;
    # two iterations cannot take its plan onto free knots: the plan of its samples stays.
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    problem = PlanningProblem(t, p, o, cyclic=True, weights=Weights(singularity=0.0),
                              tracking=Tracking(between_samples="off"))
    r = Planner(tuning=dataclasses.replace(TUNING, knots_max_iterations=2)).plan(problem)
    assert r.success and f"{KNOTS_FAILED} (" in r.message
    assert "ended max_iterations: the plan keeps its samples" in r.message
    assert r.attempts[-1].strategy is Strategy.KNOTS
    assert r.problem is not None and not r.problem.knot_mask.any() and r.t_s.size == t.size
    assert acceleration_sign_flip_run(r.trajectory.qddot_rad_s2) >= TUNING.knots_min_flip_run


def test_knots_go_round_a_closed_paths_wrap_and_stay_inside_a_short_open_one() -> None:
    t, p, o = triangle(n_samples=21)
    closed = PlanningProblem(t, p, o, cyclic=True)
    chatter = np.zeros(closed.n_intervals, dtype=bool)
    chatter[[0, 19]] = True
    mids = 0.5 * (t[:-1] + t[1:])
    np.testing.assert_allclose(_knot_times(closed, chatter, 2),
                               mids[[0, 1, 2, 17, 18, 19]], atol=1e-12)
    short = PlanningProblem(t[:7], p[:7], o[:7])  # 6 intervals, fewer than 2 x pad + 1
    chatter = np.array([False, False, True, False, False, False])
    np.testing.assert_allclose(_knot_times(short, chatter, 3), 0.5 * (t[:6] + t[1:7]),
                               atol=1e-12)
    assert _knot_times(short, chatter, 1).size == 3


def test_a_plan_crossing_the_elbow_singularity_its_guess_kept_clear_of_is_planned_again(
        ) -> None:
    # The seed triangle: from a guess at |sin q3| >= 0.75 its elbow went through sin q3 = 0
    # twice under the cost term alone; planned again with the margin as bounds, it keeps
    # 0.15; a second plan cut short keeps the first plan and says so (no samples inserted
    # after it: tracking.between_samples off).
    t, p, o = triangle()
    problem = PlanningProblem(t, p, o, cyclic=True, tracking=Tracking(between_samples="off"))
    r = Planner().plan(problem)
    assert r.success
    assert [a.strategy for a in r.attempts][-1] is Strategy.SINGULARITY_MARGINS
    assert MARGINS_ADOPTED in r.message
    assert np.abs(np.sin(r.q_rad[:, 2])).min() >= SINGULARITY_MARGIN - 1e-6
    # Its wrist also came within 17 mm of the shoulder's axis (the guess: 170 mm); the
    # second plan holds the shoulder's margin too, by rows of its own.
    assert SHOULDER_TOO in r.message
    assert np.abs(shoulder_distances_m(problem.robot, r.q_rad)).min() >= (
        SHOULDER_MARGIN_M - 1e-6)
    short = Planner(tuning=dataclasses.replace(TUNING, margins_max_iterations=3)).plan(problem)
    assert short.success and MARGINS_FAILED in short.message
    assert short.attempts[-1].strategy is Strategy.SINGULARITY_MARGINS
    assert np.abs(np.sin(short.q_rad[:, 2])).min() < 0.05
    assert "near_elbow_singularity" in {d.kind for d in short.diagnostics}
    # The ellipse never leaves its guess's margins: one plan.
    t, p, o = ellipse()
    e = Planner().plan(PlanningProblem(t, p, o, cyclic=True))
    assert Strategy.SINGULARITY_MARGINS not in [a.strategy for a in e.attempts]


@pytest.mark.parametrize("name", ["ellipse", "infinity", "triangle"])
def test_the_seed_paths_keep_the_wrist_and_the_elbow_off_their_singularities(name) -> None:
    # The ellipse's and the infinity's tool points horizontally at the top of the arm's
    # reach; postures with the wrist bent (|sin q5| ~ 0.75) reach every sample, and the
    # guess's seeds find them (the plans passed |sin q5| < 0.05 at every sample before). The
    # triangle's guess keeps the elbow clear, and the margin bounds keep its plan so (it
    # crossed sin q3 = 0 twice under the cost term alone).
    t, p, o = SEED_TRAJECTORIES[name]()
    r = plan(PlanningProblem(t, p, o, cyclic=True))
    assert r.success
    assert r.metrics.wrist_singularity_margin_min >= SINGULARITY_MARGIN
    assert r.metrics.elbow_singularity_margin_min >= SINGULARITY_MARGIN
    kinds = {d.kind for d in r.diagnostics}
    assert not kinds & {"near_wrist_singularity", "near_elbow_singularity"}
    assert plan_violations(r.problem, r) == []
