"""The reference's corners that tracking between samples leaves to the samples."""

from __future__ import annotations

import numpy as np
import pytest

from solver import PlanningProblem
from solver.corners import CORNER_ACCEL_SHARE, sharp_corners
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
