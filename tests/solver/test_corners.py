"""The reference's corners that tracking between samples leaves to the samples."""

from __future__ import annotations

import numpy as np
import pytest

from solver import PlanningProblem
from solver.corners import CORNER_ACCEL_SHARE, sharp_corners
from solver.schedule import Schedule, scheduled
from solver.trajectories import SEED_TRAJECTORIES


def _seed(name: str, cyclic: bool = True) -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES[name]()
    return PlanningProblem(t, p, o, cyclic=cyclic)


def test_the_triangles_three_corners_are_sharp_and_its_sides_are_not() -> None:
    c = sharp_corners(_seed("triangle"))
    assert c.t_s == pytest.approx([0.0, 5.455, 10.909], abs=1e-3)
    assert c.samples.tolist() == [0, 27, 54]
    # within 1 mm: dv^2 / (8 mm) at the tool, against the share of the rough bound
    assert np.all(c.need_m_s2 > CORNER_ACCEL_SHARE * c.cap_m_s2)
    assert c.need_m_s2.max() == pytest.approx(9.28, abs=0.01)


@pytest.mark.parametrize("name", ["ellipse", "infinity"])
def test_smooth_seed_paths_have_no_sharp_corner(name: str) -> None:
    assert sharp_corners(_seed(name)).samples.size == 0


def test_a_closed_paths_first_sample_frees_its_first_and_last_intervals() -> None:
    c = sharp_corners(_seed("triangle"))
    mask = c.interval_mask(99)
    assert np.flatnonzero(mask).tolist() == [0, 26, 27, 53, 54, 98]


def test_an_open_path_has_no_corner_at_its_ends() -> None:
    # the same samples open: the first and last samples turn nothing
    c = sharp_corners(_seed("triangle", cyclic=False))
    assert c.samples.tolist() == [27, 54]
    assert np.flatnonzero(c.interval_mask(99)).tolist() == [26, 27, 53, 54]


def test_a_tighter_share_names_more_corners_and_a_looser_one_fewer() -> None:
    problem = _seed("triangle")
    assert sharp_corners(problem, share=1.0).samples.tolist() == [0, 54]
    assert sharp_corners(problem, share=1e-3).samples.size > 3


def test_a_run_up_and_a_run_out_make_no_corner_where_the_followed_path_is_straight() -> None:
    # The run-up and run-out repeat the path's end samples: the chord into a standing end
    # turns by the path's whole speed, but only the followed chords count.
    t = np.linspace(0.0, 4.0, 21)
    p = np.stack([0.8 + 0.3 * t, 0.3 + 0.0 * t, 1.0 + 0.0 * t], axis=1)  # 0.3 m/s, straight
    padded = scheduled(PlanningProblem(t, p), Schedule(approach_s=1.0, run_out_s=1.0))
    assert not padded.tracked_mask.all()
    assert sharp_corners(padded).samples.size == 0
    # the same line turning 90 degrees at t = 2 s does have a corner, run-up or not
    bent = p.copy()
    bent[11:, 0] = bent[10, 0]
    bent[11:, 1] = 0.3 + 0.3 * (t[11:] - 2.0)
    padded = scheduled(PlanningProblem(t, bent), Schedule(approach_s=1.0, run_out_s=1.0))
    (k,) = sharp_corners(padded).samples
    assert padded.t_s[k] == pytest.approx(2.0)


def test_the_corners_a_plan_strays_beside_are_those_with_either_interval_beyond() -> None:
    c = sharp_corners(_seed("triangle"))  # samples 0, 27, 54 of 99 intervals
    ratio = np.ones(99)
    ratio[98] = 3.0  # the interval before the closed path's corner at 0
    ratio[27] = 2.5  # the one after the corner at 27
    ratio[40] = 9.0  # beside no corner
    assert c.strayed(ratio, 2.0).samples.tolist() == [0, 27]
    assert c.strayed(ratio, 5.0).samples.size == 0
