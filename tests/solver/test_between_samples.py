"""Tracking between samples: ``auto`` plans again holding the midpoints where a plan strays,
leaves the corners the tool cannot round to the samples, and says so."""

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
          between: str = "auto") -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES[name]()
    return PlanningProblem(t, p + np.array([0.0, 0.0, shift_m]), o, cyclic=True,
                           weights=Weights(singularity=singularity),
                           tracking=Tracking(between_samples=between))


def _errors_per_interval(problem: PlanningProblem, r: PlanResult
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Largest position (m) and orientation (deg) error per interval of the plan's exact
    motion (held accelerations, the base's arcs) against the request's interpolant, computed
    here with Pinocchio and SciPy alone."""
    tr = r.trajectory
    assert tr is not None
    t, p_ref = problem.t_s, problem.positions_world_m
    quats = problem.orientations_xyzw
    slerp = None if quats is None else Slerp(t, Rotation.from_quat(quats))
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
            s = tau / (t[k + 1] - t[k])
            pos[k] = max(pos[k], float(np.linalg.norm(p_ee - ((1 - s) * p_ref[k]
                                                               + s * p_ref[k + 1]))))
            if slerp is not None:  # else the orientation is free
                R_ref = slerp([t[k] + tau]).as_matrix()[0]
                ori[k] = max(ori[k], float(Rotation.from_matrix(R_ref.T @ R_ee).magnitude()))
    return pos, np.degrees(ori)


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner()


@pytest.fixture(scope="module")
def triangle_free_wrist(planner: Planner) -> PlanResult:
    """The triangle without the singularity term: auto's second plan is kept."""
    return planner.plan(_seed("triangle", singularity=0.0))


def test_auto_plans_the_triangle_again_holding_twice_the_tolerance_off_its_corners(
        triangle_free_wrist: PlanResult) -> None:
    r = triangle_free_wrist
    assert r.success
    assert [a.strategy for a in r.attempts][-1] is Strategy.BETWEEN_SAMPLES
    problem = _seed("triangle")
    pos, ori = _errors_per_interval(problem, r)
    corner = sharp_corners(problem).interval_mask(problem.n_intervals)
    # measured: 1.84 mm off the corners, 5.35 mm beside them (7.65 mm holding the samples)
    assert pos[~corner].max() <= 2.05e-3
    assert pos[corner].max() > 2e-3
    assert ori.max() <= 2.05 * 0.5
    (named,) = [d for d in r.diagnostics if d.kind == "reference_corner"]
    assert named.t_s == pytest.approx([0.0, 5.455, 10.909], abs=1e-3)
    assert "holding twice the tolerance between samples" in r.message


def test_auto_keeps_the_samples_plan_where_holding_between_them_takes_the_wrist_singular(
        planner: Planner) -> None:
    # Held between samples, the triangle's wrist passes |sin q5| = 0 at every sample (from its
    # own plan or any guess, the singularity term at 0.01 to 1); its samples' plan keeps 0.25.
    r = planner.plan(_seed("triangle"))
    assert r.success
    assert r.attempts[-1].strategy is Strategy.BETWEEN_SAMPLES
    assert r.metrics.wrist_singularity_margin_min >= 0.15
    assert "passed closer to the wrist singularity" in r.message
    assert "between_samples 'on'" in r.message
    assert r.metrics.position_error_between_max_m > 2e-3
    assert "beyond_tolerance_between_samples" in [d.kind for d in r.diagnostics]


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
    # At the seed's 0.1 mm the ellipse's samples' plan strays 0.29 mm between them (measured);
    # planned again, it holds 0.2 mm there, the wrist and the elbow still off their margins.
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    problem = PlanningProblem(t, p, o, cyclic=True, tracking=Tracking(
        position_tolerance_m=1e-4, between_samples="auto"))
    r = planner.plan(problem)
    assert r.success
    assert r.attempts[-1].strategy is Strategy.BETWEEN_SAMPLES and HELD_ADOPTED in r.message
    pos, ori = _errors_per_interval(problem, r)
    assert pos.max() <= 2.05e-4 and ori.max() <= 2.05 * 0.5
    assert min(r.metrics.wrist_singularity_margin_min,
               r.metrics.elbow_singularity_margin_min) >= 0.15


def test_auto_leaves_a_plan_within_twice_the_tolerance_between_samples_as_it_is(
        planner: Planner) -> None:
    r = planner.plan(_seed("ellipse"))
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    pos, ori = _errors_per_interval(_seed("ellipse"), r)
    assert pos.max() <= 2e-3 and ori.max() <= 1.0
    assert r.metrics.position_error_between_max_m == pytest.approx(pos.max(), abs=2e-4)


def test_auto_keeps_the_samples_plan_when_holding_between_them_fails() -> None:
    # Five iterations cannot take the triangle's plan to its midpoints: the first plan stays.
    short = Planner(tuning=dataclasses.replace(TUNING, between_samples_max_iterations=5))
    r = short.plan(_seed("triangle", singularity=0.0))
    assert r.success
    last = r.attempts[-1]
    assert last.strategy is Strategy.BETWEEN_SAMPLES and not last.status.value.startswith("solved")
    assert "ended max_iterations: the plan holds the samples" in r.message
    assert r.metrics.position_error_between_max_m > 5e-3
    kinds = {d.kind: d for d in r.diagnostics}
    assert "beyond_tolerance_between_samples" in kinds
    # the samples' plan strays beside all three corners: they are named as the held one's are
    assert kinds["reference_corner"].t_s == pytest.approx([0.0, 5.455, 10.909], abs=1e-3)


def test_a_plan_held_between_samples_warm_starts_a_nudged_request_in_its_own_structure(
        planner: Planner, triangle_free_wrist: PlanResult) -> None:
    r = planner.plan(_seed("triangle", shift_m=0.01, singularity=0.0),
                     warm_start=triangle_free_wrist)
    assert r.success and r.warm_started
    assert [a.strategy for a in r.attempts] == [Strategy.WARM]
    assert "reference_corner" in [d.kind for d in r.diagnostics]


def test_a_warm_re_plan_of_a_samples_plan_is_not_planned_again_and_says_so(
        planner: Planner) -> None:
    first = planner.plan(_seed("triangle"))  # auto refused its second plan (the wrist)
    r = planner.plan(_seed("triangle", shift_m=0.01), warm_start=first)
    assert r.success and r.warm_started
    assert [a.strategy for a in r.attempts] == [Strategy.WARM]
    assert "a warm re-plan is not planned again between samples" in r.message


def test_too_little_budget_left_skips_the_second_plan_and_says_so() -> None:
    no_time = Planner(tuning=dataclasses.replace(TUNING, between_samples_min_s=1e9))
    r = no_time.plan(_seed("triangle", singularity=0.0))
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    assert HELD_SKIPPED in r.message


def test_a_plan_straying_only_beside_corners_is_not_planned_again(planner: Planner) -> None:
    # A 0.4 m square at 0.2 m/s sampled every 0.25 s: its chords turn 90 degrees at the
    # corners alone, which no midpoint can hold; along the sides the tool follows its chords.
    side = np.linspace(0.0, 1.0, 9)[:-1]
    xy = np.concatenate([np.stack([side, 0 * side], 1), np.stack([1 + 0 * side, side], 1),
                         np.stack([1 - side, 1 + 0 * side], 1), np.stack([0 * side, 1 - side], 1)])
    xy = np.vstack([xy, xy[:1]])
    p = np.column_stack([0.6 + 0.4 * xy[:, 0], 0.3 + 0.4 * xy[:, 1], np.full(len(xy), 0.9)])
    problem = PlanningProblem(np.arange(len(p)) * 0.25, p, cyclic=True,
                              tracking=Tracking(between_samples="auto"))
    corners = sharp_corners(problem)
    assert corners.samples.size >= 4
    r = planner.plan(problem)
    assert r.success, r.message
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    pos, _ = _errors_per_interval(problem, r)
    beside = corners.interval_mask(problem.n_intervals)
    assert pos[~beside].max() <= 2e-3 < pos[beside].max()
    assert "reference_corner" in [d.kind for d in r.diagnostics]


def test_off_by_default_a_straying_plan_is_not_planned_again(planner: Planner) -> None:
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    r = planner.plan(PlanningProblem(t, p, o, cyclic=True, weights=Weights(singularity=0.0)))
    assert r.success
    assert Strategy.BETWEEN_SAMPLES not in [a.strategy for a in r.attempts]
    kinds = [d.kind for d in r.diagnostics]
    assert "beyond_tolerance_between_samples" in kinds and "reference_corner" in kinds
