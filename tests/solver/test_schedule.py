"""Laps, a run-up from where the robot is, a run-out to rest: one plan from rest to rest."""

from __future__ import annotations

import numpy as np
import pytest

from app.convert import request_to_problem, result_to_body
from app.examples import example
from app.schemas import PlanRequest
from solver import FixedStart, PlanningProblem, ProblemError, Tracking, plan
from solver.clearance import ClearanceKey, clearance_model
from solver.coarse import coarse_indices
from solver.explain import failure_hints
from solver.guess import initial_guess
from solver.problem import Boundary
from solver.schedule import Schedule, scheduled
from solver.trajectories import SEED_TRAJECTORIES
from solver.tuning import TUNING


def _ellipse(**kw: object) -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    return PlanningProblem(t, p, o, cyclic=True, **kw)


def test_two_laps_with_a_run_up_and_a_run_out_go_from_rest_to_rest() -> None:
    base = _ellipse()
    problem = scheduled(base, Schedule(laps=2, approach_s=3.0, run_out_s=3.0))
    t0, t_end = base.t_s[0], base.t_s[-1]
    period = t_end - t0
    # The request's clock: the run-up before its first time stamp, the laps, the run-out.
    assert problem.t_s[0] == pytest.approx(t0 - 3.0)
    assert problem.t_s[-1] == pytest.approx(t0 + 2 * period + 3.0)
    assert not problem.cyclic and problem.tracked_mask.sum() == 2 * base.t_s.size - 1
    r = plan(problem)
    assert r.success, r.message
    assert np.abs(r.qdot_rad_s[[0, -1]]).max() == 0.0
    assert np.abs(r.base_cmd[[0, -2]]).max() == 0.0
    # Both laps tracked; the run-up and run-out are free.
    on = problem.tracked_mask
    err = np.linalg.norm(r.ee_position_world_m - problem.positions_world_m, axis=1)
    assert err[on].max() <= 1e-3 + 1e-6
    assert r.metrics.position_error_norm_max_m <= 1e-3 + 1e-6
    # The answer's last JointTrajectory point does not move (Jazzy's controller accepts it).
    _, body = result_to_body(r, problem)
    last = body["ros"]["joint_trajectory"]["points"][-1]
    assert max(abs(v) for v in last["velocities"]) == 0.0
    assert body["times"][0] == pytest.approx(t0 - 3.0)


def test_the_plan_begins_at_the_robots_own_state_and_reaches_the_path_in_time() -> None:
    probe = plan(_ellipse())
    start = FixedStart(base_pose_world=tuple(probe.base_pose_world[0] + [0.3, -0.2, 0.2]),
                       q_rad=tuple(probe.q_rad[0] + 0.3))
    problem = scheduled(_ellipse(start=start), Schedule(approach_s=4.0, run_out_s=2.0))
    r = plan(problem)
    assert r.success, r.message
    assert np.allclose(r.base_pose_world[0], start.base_pose_world, atol=1e-9)
    assert np.allclose(r.q_rad[0], start.q_rad, atol=1e-9)
    k0 = int(np.argmax(problem.tracked_mask))  # the path's first sample, reached in time
    assert np.linalg.norm(r.ee_position_world_m[k0] - problem.positions_world_m[k0]) <= 1e-3


def test_a_run_up_long_enough_for_coarse_to_fine_plans_on_the_coarse_grid_too() -> None:
    # Two laps of 170 samples and a run-up: 365 samples, so the path is planned on every
    # other sample first. That grid keeps the run-up untracked (its flags once broke the
    # coarse problem) and the path's first time stamp, where the run-up must meet the path.
    t, p, o = SEED_TRAJECTORIES["ellipse"](n_samples=170)
    problem = scheduled(PlanningProblem(t, p, o, cyclic=True),
                        Schedule(laps=2, approach_s=3.0))
    idx = coarse_indices(problem, TUNING.refine)
    assert idx is not None and idx.size < 0.6 * problem.t_s.size
    first = int(np.flatnonzero(problem.tracked_mask)[0])
    assert first in idx
    r = plan(problem)
    assert r.success, r.message
    assert "refined from a plan of" in r.message
    planned = r.problem  # with any samples it inserted on the path between its own
    assert planned is not None and planned.t_s[first] == problem.t_s[first]
    err = np.linalg.norm(r.ee_position_world_m - planned.positions_world_m, axis=1)
    assert err[planned.tracked_mask].max() <= 1e-3 + 1e-6
    assert err[:first].max() > 1e-2  # the run-up is free, not tracked to the first sample


def test_laps_need_a_closed_path_and_a_sane_count() -> None:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    open_path = PlanningProblem(t, p, o)
    with pytest.raises(ProblemError) as exc:
        scheduled(open_path, Schedule(laps=2))
    assert exc.value.field == "laps"
    with pytest.raises(ProblemError) as exc:
        scheduled(_ellipse(), Schedule(approach_s=-1.0))
    assert exc.value.field == "approach_s"
    assert scheduled(_ellipse(), Schedule()) is not None


def test_a_run_up_and_a_run_out_refuse_what_they_cannot_honour() -> None:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    cases = [  # (problem, schedule, the field named)
        (_ellipse(), Schedule(approach_s=5e-5), "approach_s"),  # closer than samples may be
        (PlanningProblem(t, p, o, boundary=Boundary.FREE), Schedule(run_out_s=1.0),
         "boundary"),  # moving ends were asked for: not silently made rest
        (_ellipse(tracking=Tracking(mode="weighted")), Schedule(approach_s=1.0),
         "approach_s"),  # the weighted cost would pull the tool to the path's first sample
    ]
    for problem, schedule, field in cases:
        with pytest.raises(ProblemError) as exc:
            scheduled(problem, schedule)
        assert exc.value.field == field
    with pytest.raises(ProblemError) as exc:
        _ellipse(tracking=Tracking(mode="weighted"), tracked=np.arange(t.size) > 0)
    assert exc.value.field == "tracked"


def test_a_run_up_on_a_path_of_tenth_millisecond_steps_keeps_its_samples_that_far_apart(
        ) -> None:
    # ceil(1.05 ms / 0.1 ms) samples would sit 0.095 ms apart: refused as trajectory.times.
    t = np.arange(21) * 1e-4
    p = np.column_stack([0.6 + 0.01 * t, np.full(t.size, 0.3), np.full(t.size, 0.9)])
    schedule = Schedule(approach_s=1.05e-3)
    problem = scheduled(PlanningProblem(t, p), schedule)
    assert np.diff(problem.t_s).min() >= 1e-4 * (1 - 1e-9)
    assert problem.t_s.size == schedule.n_samples(PlanningProblem(t, p)) == 21 + 10


def test_laps_keep_the_paths_own_untracked_samples_and_the_count_is_known_before() -> None:
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    own = np.ones(t.size, bool)
    own[10:15] = False
    schedule = Schedule(laps=3, approach_s=2.0, run_out_s=1.0)
    problem = scheduled(PlanningProblem(t, p, o, cyclic=True, tracked=own), schedule)
    assert problem.t_s.size == schedule.n_samples(PlanningProblem(t, p, o, cyclic=True))
    n_up = int(np.argmax(problem.tracked_mask))
    assert n_up == 10  # 2 s at the path's 0.2 s step
    laps = problem.tracked_mask[n_up:n_up + 3 * (t.size - 1) + 1]
    np.testing.assert_array_equal(laps[:t.size], own)
    assert (~problem.tracked_mask).sum() == n_up + 3 * 5 + 5  # run-up, laps' own, run-out


def test_a_run_up_waives_no_tool_contact_and_its_samples_are_not_missed_targets() -> None:
    # The table example's tool touches the table along the path: its rows are waived there,
    # never at a run-up's sample (its target is a placeholder, the path's first).
    req = example("table")
    req["approach_s"], req["run_out_s"] = 3.0, 3.0
    problem = request_to_problem(PlanRequest(**req), max_samples=20000, max_solve_time_s=60)
    free = ~problem.tracked_mask
    model = clearance_model(problem.robot, ClearanceKey.of(problem))
    contacts = model.task_contacts(problem)
    assert contacts[~free].any() and not contacts[free].any()
    # A fixed start 1.2 m from the path: the guess's misses are counted on the path alone.
    start = FixedStart(base_pose_world=(-1.2, -1.2, 0.0))
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    far = scheduled(_ellipse(start=start), Schedule(approach_s=4.0))
    g = initial_guess(far)
    assert np.all(g.ik_error_m[~far.tracked_mask] == 0.0)
    hints = failure_hints(far, g.ik_error_m)
    assert all(min(d.t_s, default=0.0) >= t[0] for d in hints if d.kind == "hard_to_reach")


def test_a_too_long_schedule_is_refused_before_its_samples_are_built() -> None:
    req = {"trajectory": {"times": [0.0, 1e-3], "positions": [[0.5, 0.3, 1.0]] * 2},
           "approach_s": 600.0}
    with pytest.raises(ProblemError) as exc:
        request_to_problem(PlanRequest(**req), max_samples=20000, max_solve_time_s=60)
    assert exc.value.field == "approach_s" and "600002 samples" in str(exc.value)  # 2 + 600 s/ms
