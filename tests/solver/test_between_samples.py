"""Tracking between samples: ``auto`` inserts samples of the request's interpolant where a
plan strays and plans again from it; ``on`` holds the midpoints but beside the corners the tool
cannot round; ``off`` the samples only, and says where the plan strays."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from evaluation.recheck import world_ee
from solver import PlanningProblem, Tracking, Weights
from solver.corners import sharp_corners
from solver.result import PlanResult, Strategy
from solver.solve import HELD_ADOPTED, HELD_SKIPPED, Planner
from solver.trajectories import SEED_TRAJECTORIES
from solver.tuning import TUNING

STEPS = 32  # instants an interval of the check


def _seed(name: str, shift_m: float = 0.0, singularity: float = Weights().singularity,
          between: str = "auto", knots: str = "auto") -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES[name]()
    return PlanningProblem(t, p + np.array([0.0, 0.0, shift_m]), o, cyclic=True,
                           weights=Weights(singularity=singularity),
                           tracking=Tracking(between_samples=between, knots=knots))


def _errors_per_interval(problem: PlanningProblem, r: PlanResult
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Largest position (m) and orientation (deg) error per interval of the plan's exact
    motion (held accelerations, the base's arcs) against ``problem``'s interpolant (the
    request's: linear positions, slerp), one per interval of the plan's own samples (with
    those it inserted), computed here with Pinocchio and SciPy alone."""
    tr = r.trajectory
    assert tr is not None
    t = r.t_s
    quats = problem.orientations_xyzw
    slerp = None if quats is None else Slerp(problem.t_s, Rotation.from_quat(quats))
    pos, ori = np.zeros(t.size - 1), np.zeros(t.size - 1)
    for k in range(t.size - 1):
        for tau in np.linspace(0.0, t[k + 1] - t[k], STEPS + 1)[1:-1]:
            q = tr.q_rad[k] + tr.qdot_rad_s[k] * tau + 0.5 * tr.qddot_rad_s2[k] * tau ** 2
            x, y, phi = tr.base_pose_world[k]
            v, om = tr.base_cmd[k]
            half = 0.5 * om * tau
            chord = v * tau * (math.sin(half) / half if abs(half) > 1e-12 else 1.0)
            base = np.array([x + chord * math.cos(phi + half), y + chord * math.sin(phi + half),
                             phi + om * tau])
            p_ee, R_ee = world_ee(problem.robot.name, q, base)
            p_ref = [np.interp(t[k] + tau, problem.t_s, problem.positions_world_m[:, i])
                     for i in range(3)]
            pos[k] = max(pos[k], float(np.linalg.norm(p_ee - p_ref)))
            if slerp is not None:  # else the orientation is free
                R_ref = slerp([t[k] + tau]).as_matrix()[0]
                ori[k] = max(ori[k], float(Rotation.from_matrix(R_ref.T @ R_ee).magnitude()))
    return pos, np.degrees(ori)


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner()


@pytest.fixture(scope="module")
def triangle_auto(planner: Planner) -> PlanResult:
    """The seed triangle with ``auto``: its samples' plan strays 7.7 mm between them."""
    return planner.plan(_seed("triangle"))


def test_auto_inserts_samples_where_the_triangle_strays_and_holds_twice_the_tolerance(
        triangle_auto: PlanResult) -> None:
    r, request = triangle_auto, _seed("triangle")
    assert r.success and r.attempts[-1].strategy is Strategy.BETWEEN_SAMPLES
    assert HELD_ADOPTED in r.message
    planned = r.problem
    assert planned is not None and planned.inserted is not None
    # the request's samples, every one, and the inserted ones on its chords and slerps
    inserted = planned.inserted_mask
    assert r.t_s.size == request.t_s.size + inserted.sum() and inserted.sum() > 0
    np.testing.assert_array_equal(r.t_s[~inserted], request.t_s)
    for i in range(3):
        np.testing.assert_allclose(planned.positions_world_m[inserted, i], np.interp(
            r.t_s[inserted], request.t_s, request.positions_world_m[:, i]), atol=1e-12)
    R = Slerp(request.t_s, Rotation.from_quat(request.orientations_xyzw))(r.t_s[inserted])
    gap = (R.inv() * Rotation.from_quat(planned.orientations_xyzw[inserted])).magnitude()
    assert gap.max() < 1e-9
    # measured: 1.55 mm / 0.59 deg between samples (7.7 mm / 0.97 deg on the samples alone),
    # the wrist and the elbow no closer to their singularities than the margin
    pos, ori = _errors_per_interval(request, r)
    assert pos.max() <= 2.05e-3 and ori.max() <= 2.05 * 0.5
    assert min(r.metrics.wrist_singularity_margin_min,
               r.metrics.elbow_singularity_margin_min) >= 0.15 - 1e-9
    assert r.metrics.position_error_between_max_m == pytest.approx(pos.max(), abs=2e-4)


def test_a_plan_with_inserted_samples_passes_the_independent_recheck(
        triangle_auto: PlanResult) -> None:
    from evaluation.recheck import plan_violations

    assert triangle_auto.problem is not None
    assert plan_violations(triangle_auto.problem, triangle_auto) == []


def test_on_holds_the_midpoints_and_says_where_it_passes_the_wrist_singularity(
        planner: Planner) -> None:
    problem = _seed("triangle", between="on")
    r = planner.plan(problem)
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    pos, _ = _errors_per_interval(problem, r)
    assert pos[~sharp_corners(problem).interval_mask(problem.n_intervals)].max() <= 2.05e-3
    kinds = [d.kind for d in r.diagnostics]
    assert "reference_corner" in kinds and "near_wrist_singularity" in kinds


def test_auto_holds_the_ellipse_within_twice_the_seeds_tolerance_between_samples(
        planner: Planner) -> None:
    # At the seed's 0.1 mm the ellipse's samples' plan strays 0.29 mm between them (measured).
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    problem = PlanningProblem(t, p, o, cyclic=True, tracking=Tracking(
        position_tolerance_m=1e-4, between_samples="auto"))
    r = planner.plan(problem)
    assert r.success
    assert r.attempts[-1].strategy is Strategy.BETWEEN_SAMPLES and HELD_ADOPTED in r.message
    assert r.t_s.size > t.size
    pos, ori = _errors_per_interval(problem, r)
    assert pos.max() <= 2.05e-4 and ori.max() <= 2.05 * 0.5
    assert min(r.metrics.wrist_singularity_margin_min,
               r.metrics.elbow_singularity_margin_min) >= 0.15


def test_auto_leaves_a_plan_within_twice_the_tolerance_between_samples_as_it_is(
        planner: Planner) -> None:
    r = planner.plan(_seed("ellipse"))
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    assert r.problem is not None and r.problem.inserted is None and r.t_s.size == 100
    pos, ori = _errors_per_interval(_seed("ellipse"), r)
    assert pos.max() <= 2e-3 and ori.max() <= 1.0
    assert r.metrics.position_error_between_max_m == pytest.approx(pos.max(), abs=2e-4)


def test_auto_keeps_the_samples_plan_when_planning_again_fails() -> None:
    # Five iterations cannot take the triangle's plan onto the samples inserted: it stays.
    # (Without the singularity term its accelerations chatter: knots off, to see the samples'
    # plan alone.)
    short = Planner(tuning=dataclasses.replace(TUNING, between_samples_max_iterations=5))
    r = short.plan(_seed("triangle", singularity=0.0, knots="off"))
    assert r.success
    last = r.attempts[-1]
    assert last.strategy is Strategy.BETWEEN_SAMPLES and not last.status.value.startswith("solved")
    assert "ended max_iterations: the plan holds its samples" in r.message
    assert r.t_s.size == 100 and r.problem is not None and r.problem.inserted is None
    assert r.metrics.position_error_between_max_m > 5e-3
    kinds = {d.kind: d for d in r.diagnostics}
    assert "beyond_tolerance_between_samples" in kinds
    # the samples' plan strays beside all three corners: they are named
    assert kinds["reference_corner"].t_s == pytest.approx([0.0, 5.455, 10.909], abs=1e-3)


def test_a_warm_re_plan_inserts_the_samples_of_the_plan_it_starts_from_and_stays_warm(
        planner: Planner, triangle_auto: PlanResult) -> None:
    r = planner.plan(_seed("triangle", shift_m=0.01), warm_start=triangle_auto)
    assert r.success and r.warm_started
    assert [a.strategy for a in r.attempts] == [Strategy.WARM]
    np.testing.assert_array_equal(r.t_s, triangle_auto.t_s)
    assert r.problem is not None and triangle_auto.problem is not None
    np.testing.assert_array_equal(r.problem.inserted_mask, triangle_auto.problem.inserted_mask)
    np.testing.assert_allclose(r.problem.positions_world_m[:, 2],
                               triangle_auto.problem.positions_world_m[:, 2] + 0.01, atol=1e-12)


def test_a_warm_re_plan_on_a_later_clock_inserts_at_the_same_places_of_its_intervals(
        planner: Planner, triangle_auto: PlanResult) -> None:
    later = _seed("triangle", shift_m=0.01)
    later = dataclasses.replace(later, t_s=later.t_s + 5.0)  # the next layer, 5 s on
    r = planner.plan(later, warm_start=triangle_auto)
    assert r.success and r.warm_started
    np.testing.assert_allclose(r.t_s, triangle_auto.t_s + 5.0, atol=1e-9)


def test_a_request_off_between_samples_is_not_given_a_warm_plans_inserted_samples(
        planner: Planner, triangle_auto: PlanResult) -> None:
    from solver.solve import warm_start_fits

    off = _seed("triangle", shift_m=0.01, between="off")
    assert triangle_auto.warm_start is not None
    assert not warm_start_fits(off, triangle_auto.warm_start)
    assert warm_start_fits(_seed("triangle", shift_m=0.01), triangle_auto.warm_start)


def test_a_warm_re_plan_that_strays_inserts_nothing_and_says_so(planner: Planner) -> None:
    first = planner.plan(_seed("triangle", between="off"))  # strays 7.7 mm, none inserted
    r = planner.plan(_seed("triangle", shift_m=0.01), warm_start=first)
    assert r.success and r.warm_started
    assert [a.strategy for a in r.attempts] == [Strategy.WARM]
    assert r.t_s.size == 100
    assert "a warm re-plan keeps the samples of the plan it starts from" in r.message


def test_too_little_budget_left_skips_the_second_plan_and_says_so() -> None:
    no_time = Planner(tuning=dataclasses.replace(TUNING, between_samples_min_s=1e9))
    r = no_time.plan(_seed("triangle", singularity=0.0))
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    assert HELD_SKIPPED in r.message


def test_samples_are_not_inserted_beyond_the_growth_cap_and_the_plan_says_so() -> None:
    capped = Planner(tuning=dataclasses.replace(TUNING, between_samples_max_growth=1.05))
    r = capped.plan(_seed("triangle"))
    assert r.success and r.t_s.size <= 105
    assert HELD_SKIPPED in r.message and "more than 105 samples" in r.message


def test_auto_rounds_the_corners_of_a_square_with_samples_inserted_beside_them(
        planner: Planner) -> None:
    # A 0.4 m square at 0.2 m/s sampled every 0.25 s: its chords turn 90 degrees at the
    # corners, which the rough bound of solver.corners calls too sharp to round within the
    # tolerance; with samples inserted beside them the plan holds twice the tolerance there
    # too (measured 1.48 mm; 33 samples -> 57).
    side = np.linspace(0.0, 1.0, 9)[:-1]
    xy = np.concatenate([np.stack([side, 0 * side], 1), np.stack([1 + 0 * side, side], 1),
                         np.stack([1 - side, 1 + 0 * side], 1), np.stack([0 * side, 1 - side], 1)])
    xy = np.vstack([xy, xy[:1]])
    p = np.column_stack([0.6 + 0.4 * xy[:, 0], 0.3 + 0.4 * xy[:, 1], np.full(len(xy), 0.9)])
    problem = PlanningProblem(np.arange(len(p)) * 0.25, p, cyclic=True,
                              tracking=Tracking(between_samples="auto"))
    assert sharp_corners(problem).samples.size >= 4
    r = planner.plan(problem)
    assert r.success, r.message
    assert r.attempts[-1].strategy is Strategy.BETWEEN_SAMPLES and r.t_s.size > len(p)
    pos, _ = _errors_per_interval(problem, r)
    assert pos.max() <= 2.05e-3


def test_off_a_straying_plan_is_not_planned_again(planner: Planner) -> None:
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    r = planner.plan(PlanningProblem(t, p, o, cyclic=True, weights=Weights(singularity=0.0),
                                     tracking=Tracking(between_samples="off", knots="off")))
    assert r.success
    assert {Strategy.BETWEEN_SAMPLES, Strategy.KNOTS}.isdisjoint(a.strategy for a in r.attempts)
    kinds = [d.kind for d in r.diagnostics]
    assert "beyond_tolerance_between_samples" in kinds and "reference_corner" in kinds
