"""Samples inserted on the request's interpolant: where they lie, what they are marked, and
that the interpolant of the new samples is the request's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from solver import PlanningProblem
from solver.problem import MIN_SAMPLE_SPACING_S
from solver.schedule import Schedule, scheduled
from solver.subdivide import (
    inserted,
    inserted_as,
    inserted_at,
    midpoint_times,
    parts_for,
    split_times,
)
from solver.trajectories import SEED_TRAJECTORIES


def _triangle() -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    return PlanningProblem(t, p, o, cyclic=True)


def test_inserted_samples_lie_on_the_chords_and_slerps_of_the_request() -> None:
    request = _triangle()
    rng = np.random.default_rng(0)
    times = np.sort(rng.uniform(request.t_s[0], request.t_s[-1], 40))
    out = inserted(request, times)
    mask = out.inserted_mask
    assert mask.sum() == 40 and out.t_s.size == request.t_s.size + 40
    np.testing.assert_array_equal(out.t_s[~mask], request.t_s)
    np.testing.assert_array_equal(out.positions_world_m[~mask], request.positions_world_m)
    np.testing.assert_array_equal(out.t_s[mask], times)
    for i in range(3):  # positions linear in time between the request's samples
        np.testing.assert_allclose(out.positions_world_m[mask, i], np.interp(
            times, request.t_s, request.positions_world_m[:, i]), atol=1e-12)
    want = Slerp(request.t_s, Rotation.from_quat(request.orientations_xyzw))(times)
    got = Rotation.from_quat(out.orientations_xyzw[mask])
    assert (want.inv() * got).magnitude().max() < 1e-9


def test_the_interpolant_of_the_new_samples_is_the_requests() -> None:
    # Why tracking the new samples' interpolant is tracking the request's: chords split at
    # points on them, slerps split at their own parameter.
    request = _triangle()
    out = inserted(request, split_times(request, np.full(request.n_intervals, 3)))
    instants = np.linspace(request.t_s[0], request.t_s[-1], 2001)
    for i in range(3):
        np.testing.assert_allclose(np.interp(instants, out.t_s, out.positions_world_m[:, i]),
                                   np.interp(instants, request.t_s,
                                             request.positions_world_m[:, i]), atol=1e-12)
    a = Slerp(request.t_s, Rotation.from_quat(request.orientations_xyzw))(instants)
    b = Slerp(out.t_s, Rotation.from_quat(out.orientations_xyzw))(instants)
    assert (a.inv() * b).magnitude().max() < 1e-9


def test_a_path_without_orientations_gets_none_and_a_second_insertion_keeps_the_marks() -> None:
    t = np.linspace(0.0, 4.0, 5)
    p = np.column_stack([0.8 + 0.1 * t, 0.2 + 0 * t, 0.9 + 0 * t])
    once = inserted(PlanningProblem(t, p), np.array([0.5]))
    assert once.orientations_xyzw is None
    twice = inserted(once, np.array([0.25, 2.5]))
    np.testing.assert_array_equal(twice.t_s, [0.0, 0.25, 0.5, 1.0, 2.0, 2.5, 3.0, 4.0])
    np.testing.assert_array_equal(twice.inserted_mask,
                                  [False, True, True, False, False, True, False, False])


def test_a_sample_inserted_beside_a_run_up_is_refused_and_one_on_the_path_tracked() -> None:
    # Untracked beside a run-up, it would pass for a free knot whose target is the run-up's
    # placeholder (measured between samples against it).
    t = np.linspace(0.0, 4.0, 5)
    p = np.column_stack([0.8 + 0.1 * t, 0.2 + 0 * t, 0.9 + 0 * t])
    run = scheduled(PlanningProblem(t, p), Schedule(approach_s=2.0))
    assert not run.tracked_mask[0]
    with pytest.raises(ValueError, match="on the path only"):
        inserted(run, np.array([run.t_s[0] + 0.5, 0.5]))
    for knots in (False, True):
        with pytest.raises(ValueError, match="on the path only"):
            inserted(run, np.array([run.t_s[0] + 0.5]), knots=knots)
    out = inserted(run, np.array([0.5]))
    assert out.tracked_mask[int(np.searchsorted(out.t_s, 0.5))]


@pytest.mark.parametrize("times", [[-1.0], [0.0], [1.0], [4.0], [1.0 + 1e-6]])
def test_samples_outside_the_intervals_or_on_a_sample_are_refused(times: list[float]) -> None:
    t = np.linspace(0.0, 4.0, 5)
    p = np.column_stack([0.8 + 0.1 * t, 0.2 + 0 * t, 0.9 + 0 * t])
    with pytest.raises(ValueError):
        inserted(PlanningProblem(t, p), np.array(times))


def test_no_samples_to_insert_leave_the_problem_itself() -> None:
    request = _triangle()
    assert inserted(request, np.zeros(0)) is request


def test_split_times_divide_each_interval_evenly_and_never_too_close() -> None:
    t = np.array([0.0, 1.0, 1.0003, 2.0])
    p = np.column_stack([0.8 + 0.1 * t, 0.2 + 0 * t, 0.9 + 0 * t])
    got = split_times(PlanningProblem(t, p), np.array([4, 8, 1]))
    # the 0.3 ms interval can take 3 parts of 0.1 ms, not 8
    np.testing.assert_allclose(got, [0.25, 0.5, 0.75, 1.0001, 1.0002], atol=1e-12)


def test_parts_grow_with_the_error_and_stay_within_bounds() -> None:
    ratio = np.array([0.5, 2.5, 8.0, 100.0, 3.0])
    straying = np.array([False, True, True, True, False])
    np.testing.assert_array_equal(parts_for(ratio, straying, 4), [1, 3, 4, 4, 1])
    np.testing.assert_array_equal(parts_for(ratio, straying, 2), [1, 2, 2, 2, 1])


def test_inserted_samples_are_found_again_on_another_clock_at_the_same_fractions() -> None:
    request = _triangle()
    out = inserted(request, split_times(request, np.where(np.arange(request.n_intervals) % 7,
                                                          1, 3)))
    at = inserted_at(out)
    assert at is not None and at.shape == (out.inserted_mask.sum(), 3)
    assert not at[:, 2].any()  # tracked samples, no free knots
    later = dataclasses.replace(request, t_s=2.0 * request.t_s + 5.0)
    again = inserted_as(later, at)
    np.testing.assert_allclose(again.t_s, 2.0 * out.t_s + 5.0, atol=1e-9)
    np.testing.assert_array_equal(again.inserted_mask, out.inserted_mask)
    short = dataclasses.replace(request, t_s=request.t_s[:10],
                                positions_world_m=request.positions_world_m[:10],
                                orientations_xyzw=request.orientations_xyzw[:10], cyclic=False)
    with pytest.raises(ValueError):
        inserted_as(short, at)


def test_free_knots_lie_on_the_interpolant_untracked_and_samples_beside_them_are_tracked(
        ) -> None:
    request = _triangle()
    every = np.ones(request.n_intervals, dtype=bool)
    knotted = inserted(request, midpoint_times(request, every), knots=True)
    knot = knotted.knot_mask
    assert knot.sum() == request.n_intervals and np.array_equal(knot, knotted.inserted_mask)
    assert not knotted.tracked_mask[knot].any() and knotted.followed_mask.all()
    mid = 0.5 * (request.positions_world_m[:-1] + request.positions_world_m[1:])
    np.testing.assert_allclose(knotted.positions_world_m[knot], mid, atol=1e-12)
    # A sample inserted between a knot and a tracked sample is tracked, not a knot.
    both = inserted(knotted, knotted.t_s[:1] + 0.25 * np.diff(knotted.t_s[:2]))
    assert both.tracked_mask[1] and both.inserted_mask[1] and not both.knot_mask[1]
    # Found again on another clock as knots and samples.
    at = inserted_at(both)
    assert at is not None and at[:, 2].sum() == request.n_intervals
    later = inserted_as(dataclasses.replace(request, t_s=3.0 * request.t_s), at)
    np.testing.assert_array_equal(later.knot_mask, both.knot_mask)
    np.testing.assert_array_equal(later.tracked_mask, both.tracked_mask)
    np.testing.assert_allclose(later.t_s, 3.0 * both.t_s, atol=1e-9)


def test_midpoints_of_intervals_too_short_to_halve_are_left_out() -> None:
    request = _triangle()
    h = MIN_SAMPLE_SPACING_S
    t = np.concatenate([[0.0, 1.5 * h], 1.5 * h + np.arange(1, request.t_s.size - 1) * 0.2])
    short = dataclasses.replace(request, t_s=t)
    got = midpoint_times(short, np.array([True, True] + [False] * (short.n_intervals - 2)))
    np.testing.assert_allclose(got, [1.5 * h + 0.1])
