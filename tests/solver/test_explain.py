"""Hints at why a plan failed, from the request alone."""

from __future__ import annotations

import pytest

from solver import PlanningProblem
from solver.explain import failure_hints
from solver.problem import Tracking, TrackingMode
from solver.trajectories import SEED_TRAJECTORIES


def _seed(name: str, between: bool) -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES[name]()
    return PlanningProblem(t, p, o, cyclic=True,
                           tracking=Tracking(TrackingMode.EXACT, between_samples=between))


def test_the_triangles_sharp_corners_are_named_when_tracked_between_samples() -> None:
    # Constant speed round the polygon: at the samples nearest its two 34-degree corners
    # (t = 0 and 10.9 s) the chords turn so that staying within 1 mm of them takes up to 9.3
    # m/s^2 at the tool, above the ~5.6 the limits give; the 113-degree corner takes 3.1.
    (hint,) = [d for d in failure_hints(_seed("triangle", True), None)
               if d.kind == "reference_corner"]
    assert hint.t_s == pytest.approx([0.0, 10.909], abs=1e-3)
    assert hint.value > hint.limit
    assert "between_samples" in hint.message


@pytest.mark.parametrize("name,between", [("triangle", False), ("ellipse", True),
                                          ("infinity", True)])
def test_smooth_paths_or_sample_tracking_get_no_corner_hint(name: str, between: bool) -> None:
    assert not [d for d in failure_hints(_seed(name, between), None)
                if d.kind == "reference_corner"]
