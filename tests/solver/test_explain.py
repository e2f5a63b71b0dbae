"""Hints at why a plan failed, from the request alone."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver import PlanningProblem
from solver.explain import (
    SHOULDER_MARGIN_M,
    SINGULARITY_MARGIN,
    binding_limits,
    failure_hints,
    plan_advisories,
    ramp_bound_steps,
)
from solver.metrics import DenseMetrics
from solver.problem import Tracking, TrackingMode
from solver.solve import plan
from solver.trajectories import SEED_TRAJECTORIES
from solver.transcription import command_step_bounds


def _seed(name: str, between: bool) -> PlanningProblem:
    t, p, o = SEED_TRAJECTORIES[name]()
    return PlanningProblem(t, p, o, cyclic=True,
                           tracking=Tracking(TrackingMode.EXACT, between_samples=between))


def test_the_triangles_sharp_corners_are_named_when_tracked_between_samples() -> None:
    # Constant speed round the polygon: at the samples nearest its two 34-degree corners
    # (t = 0 and 10.9 s) the chords turn so that staying within 1 mm of them takes up to 9.3
    # m/s^2 at the tool, above the ~5.6 the limits give; the 113-degree corner takes 3.1:
    # all three are left to the samples (solver.corners), and a failed plan says so.
    (hint,) = [d for d in failure_hints(_seed("triangle", True), None)
               if d.kind == "reference_corner"]
    assert hint.t_s == pytest.approx([0.0, 5.455, 10.909], abs=1e-3)
    assert hint.value > hint.limit
    assert "between_samples 'auto'" in hint.message


@pytest.mark.parametrize("name,between", [("triangle", False), ("ellipse", True),
                                          ("infinity", True)])
def test_smooth_paths_or_sample_tracking_get_no_corner_hint(name: str, between: bool) -> None:
    assert not [d for d in failure_hints(_seed(name, between), None)
                if d.kind == "reference_corner"]


def test_the_triangles_plan_says_where_it_strays_between_samples() -> None:
    problem = _seed("triangle", False)
    r = plan(problem)
    assert r.success
    kinds = {d.kind: d for d in r.diagnostics}
    beyond = kinds["beyond_tolerance_between_samples"]
    # the instants named are where the dense evaluation is beyond 1 mm: the corners' spans
    assert beyond.value == r.metrics.position_error_between_max_m > 2e-3 and beyond.t_s
    assert "tracking.between_samples" in beyond.message


def test_a_path_forced_through_the_wrist_singularity_says_where_with_time_stamps() -> None:
    # The ellipse with wrist_2 held within +-0.08 rad by the request's limits: no posture
    # keeps |sin q5| at 0.15, so the plan must say where it passes closer.
    seed = _seed("ellipse", False)
    lo, hi = list(seed.limits.q_min_rad), list(seed.limits.q_max_rad)
    lo[4], hi[4] = -0.08, 0.08
    problem = dataclasses.replace(seed, limits=dataclasses.replace(
        seed.limits, q_min_rad=tuple(lo), q_max_rad=tuple(hi)))
    r = plan(problem)
    assert r.success
    (near,) = [d for d in r.diagnostics if d.kind == "near_wrist_singularity"]
    q5 = np.abs(np.sin(r.trajectory.q_rad[:, 4]))
    assert near.value == pytest.approx(q5.min()) and near.limit == SINGULARITY_MARGIN
    assert near.t_s == pytest.approx(r.t_s[q5 < SINGULARITY_MARGIN][:50].tolist())
    assert min(near.t_s) < 5.0 < max(near.t_s)
    assert f"{near.t_s[0]:.3f}" in near.message and "weights.singularity" in near.message


def _dense(count: int = 0, first: tuple[float, ...] = (), last: float | None = None
           ) -> DenseMetrics:
    return DenseMetrics(None, None, None, 2e-3, 0.1, count, first, last)


def test_advisories_name_only_what_is_there() -> None:
    problem = _seed("ellipse", False)
    q = np.tile([0.0, -1.0, 1.2, 0.0, 1.2, 0.0], (problem.t_s.size, 1))  # |sin| 0.93 / 0.93
    assert plan_advisories(problem, q, _dense()) == []
    q[10:13, 4] = 0.05
    (wrist,) = plan_advisories(problem, q, _dense())
    assert wrist.kind == "near_wrist_singularity"
    assert wrist.t_s == pytest.approx(problem.t_s[10:13].tolist())
    (beyond,) = plan_advisories(problem, np.tile([0.0, -1.0, 1.2, 0.0, 1.2, 0.0], (100, 1)),
                                _dense(3, (1.5, 1.6, 7.0), 7.0))
    assert beyond.kind == "beyond_tolerance_between_samples" and beyond.t_s == [1.5, 1.6, 7.0]
    assert "3 instants" in beyond.message and "7.000" in beyond.message


def test_the_corner_hint_is_for_exact_tracking_between_samples_only() -> None:
    t, p, o = SEED_TRAJECTORIES["triangle"]()
    weighted = PlanningProblem(t, p, o, cyclic=True,
                               tracking=Tracking(TrackingMode.WEIGHTED, between_samples=True))
    assert not [d for d in failure_hints(weighted, None) if d.kind == "reference_corner"]


def test_a_wrist_over_the_shoulder_axis_is_advised_with_its_time_stamps() -> None:
    # q4 = 0.52 puts the wrist_3 joint within a few mm of joint 1's axis in the arm's plane
    # (the shoulder factor a2 c2 + a3 c23 - d5 s234 of the UR5e nearly 0); q = -1 / 1.2 is
    # 0.63 m from it.
    problem = _seed("ellipse", False)
    q = np.tile([0.0, -1.0, 1.2, 0.0, 1.2, 0.0], (problem.t_s.size, 1))
    q[20:24] = [0.3, -2.5, 1.98, 0.52, 1.0, 0.0]
    (shoulder,) = plan_advisories(problem, q, _dense())
    assert shoulder.kind == "near_shoulder_singularity" and shoulder.limit == SHOULDER_MARGIN_M
    assert shoulder.t_s == pytest.approx(problem.t_s[20:24].tolist())
    assert shoulder.value < 0.01 and f"{problem.t_s[20]:.3f}" in shoulder.message


def _held_commands(problem: PlanningProblem) -> np.ndarray:
    """(N+1, 2) base commands (v, omega) held at 0.2 m/s / 0.1 rad/s: no step anywhere."""
    return np.tile([0.2, 0.1], (problem.t_s.size, 1))


def _closed(cmd: np.ndarray) -> np.ndarray:
    """``cmd`` as a closed path's: the row after its last sample is its first command."""
    cmd[-1] = cmd[0]
    return cmd


def test_base_command_steps_beyond_the_ramp_bound_are_advised_with_the_drivers_stray() -> None:
    problem = _seed("ellipse", False)  # 0.2 s samples: the bound, not 0.2 s x 2 m/s^2, binds
    q = np.tile([0.0, -1.0, 1.2, 0.0, 1.2, 0.0], (problem.t_s.size, 1))
    cmd = _held_commands(problem)
    step_v, step_w = command_step_bounds(problem)
    cmd[30:, 0] += 0.99 * step_v  # within the bound, the closed path's wrap too
    assert plan_advisories(problem, q, _dense(), _closed(cmd)) == []
    cmd = _held_commands(problem)
    cmd[40:60, 0] += 0.2  # 0.2 m/s at once at sample 40 and back at 60, a turn-rate step at
    cmd[50:, 1] += 2.0 * step_w  # 50 and back at the wrap (sample N, the last command's end)
    (ramp,) = plan_advisories(problem, q, _dense(), _closed(cmd))
    assert ramp.kind == "base_ramp_error"
    assert ramp.t_s == pytest.approx(problem.t_s[[40, 50, 60, -1]].tolist())
    # a driver ramping at 2 m/s^2 strays 0.2^2 / (8 x 2) = 2.5 mm on the centred stream
    assert ramp.value == pytest.approx(0.2 ** 2 / 16.0, rel=1e-9)
    assert ramp.limit == problem.limits.base_ramp_error_m
    assert "2.5 mm" in ramp.message and f"{problem.t_s[40]:.3f}" in ramp.message
    free = dataclasses.replace(problem, limits=dataclasses.replace(
        problem.limits, base_ramp_error_m=float("inf")))
    assert plan_advisories(free, q, _dense(), cmd) == []


def test_a_failure_pressing_the_ramp_bound_names_it_where_it_binds_only() -> None:
    problem = _seed("ellipse", False)
    cmd = _held_commands(problem)
    step_v, _ = command_step_bounds(problem)
    cmd[20:, 0] += step_v  # at the bound
    cmd[60:, 0] += 0.5 * step_v  # half of it; back by 1.5 times it at the wrap
    pressed = ramp_bound_steps(problem, _closed(cmd), 0.99)
    N = problem.n_intervals
    assert np.flatnonzero(pressed[:, 0]).tolist() == [19, N - 1] and not pressed[:, 1].any()
    qd = np.zeros((problem.t_s.size, 6))
    (binding,) = [d for d in binding_limits(problem, qd, qd, cmd)
                  if "base_ramp_error_m" in d.message]
    assert binding.t_s == pytest.approx(problem.t_s[[20, N]].tolist())
    assert binding.limit == pytest.approx(step_v) and binding.value == pytest.approx(1.5 * step_v)
    # Where the intervals are so short that the acceleration limit is the tighter bound,
    # the ramp bound does not bind (2 ms x 2 m/s^2 = 0.004 m/s < 0.063).
    dense = dataclasses.replace(problem, t_s=problem.t_s * 0.01)
    assert not ramp_bound_steps(dense, cmd, 0.99).any()
