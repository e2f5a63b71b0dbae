"""The exact clearance behind a plan's metrics and checks: compiled or not, in one piece or in
windows, at the constrained instants or densely, the same figures."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

import solver.solve as solve
from robots.frames import integrate_unicycle
from solver import PlanningProblem
from solver.clearance import (
    DENSE_STEPS,
    ClearanceKey,
    ClearanceModel,
    clearance_report,
    obstacle_parameters,
)
from solver.compiled import Compilation, CompilerSettings, StageCompiler
from solver.metrics import Batched, dense_metrics, ee_poses_world
from solver.problem import Collision, Environment, Obstacle, ObstacleShape, Tracking
from solver.trajectories import ellipse

OBSTACLES = (
    # Inside the MiR's body early on (the base drives through it): its rows fall short.
    Obstacle(ObstacleShape.BOX, (0.0, 0.0, 0.2), size_m=(1.0, 0.6, 0.3), yaw_rad=0.3),
    Obstacle(ObstacleShape.CYLINDER, (0.9, 0.7, 0.5), radius_m=0.3, height_m=1.0),
    Obstacle(ObstacleShape.SPHERE, (0.0, 0.0, 0.0), radius_m=0.05),  # placed on the path
)


@pytest.fixture(scope="module")
def moving() -> tuple[PlanningProblem, tuple[np.ndarray, ...]]:
    """A made-up motion (joints swinging, the base driving an arc) against the ellipse's
    targets, with obstacles the robot runs into and one on the tool's path at sample 18
    (its tool rows are waived there), collision on with a 5 cm margin."""
    t, p, o = ellipse(n_samples=61)
    ball = dataclasses.replace(OBSTACLES[2], center_m=tuple(p[18]))
    problem = PlanningProblem(t, p, o, cyclic=False,
                              environment=Environment(obstacles=(*OBSTACLES[:2], ball)),
                              collision=Collision(clearance_m=0.05))
    q0 = np.asarray(problem.robot.spec.q_nominal_rad, dtype=float)
    w = np.linspace(0.5, 1.5, q0.size)
    q = q0 + 0.4 * np.sin(w * t[:, None])
    qd = 0.4 * w * np.cos(w * t[:, None])
    qdd = -0.4 * w**2 * np.sin(w * t[:, None])
    cmd = np.column_stack([np.full(t.size, 0.1), np.full(t.size, 0.08)])
    base = integrate_unicycle(np.zeros(3), cmd, t)
    return problem, (q, qd, qdd, base, cmd)


@pytest.mark.parametrize("window", [1, 7, 10**6])
def test_dense_metrics_give_the_constrained_instants_report(moving, window):
    problem, rows = moving
    at_two = clearance_report(problem, *rows, steps=2)
    d = dense_metrics(problem, *rows, window=window)
    assert len(at_two.shortfalls) == 4  # the worst four rows, each short at many instants
    assert max(len(s.t_s) for s in at_two.shortfalls) == 50
    assert (d.constrained_clearance_min_m, d.constrained_clearance_pair,
            d.constrained_clearance_t_s, d.clearance_shortfalls) == (
        at_two.min_m, at_two.pair, at_two.t_s, at_two.shortfalls)
    dense = clearance_report(problem, *rows, steps=DENSE_STEPS)
    assert (d.clearance_min_m, d.clearance_pair, d.clearance_t_s) == (
        dense.min_m, dense.pair, dense.t_s)
    assert dense.shortfalls == at_two.shortfalls


def test_waived_tool_rows_stay_out_of_every_window(moving):
    # The path runs through a ball where the motion's tool is at sample 18, and the tool
    # keeps 0.3 m from obstacles: its rows are the shortest, save where the task waives them.
    problem, rows = moving
    tool_18 = ee_poses_world(problem.robot, rows[0], rows[3])[0][18]
    p = problem.positions_world_m.copy()
    p[18] = tool_18
    ball = Obstacle(ObstacleShape.SPHERE, tuple(tool_18), radius_m=0.05)
    problem = dataclasses.replace(problem, positions_world_m=p,
                                  environment=Environment(obstacles=(ball,)),
                                  collision=Collision(tool_clearance_m=0.3))
    model = ClearanceModel(problem.robot, ClearanceKey.of(problem))
    waived = np.flatnonzero(model.task_contacts(problem).any(axis=1))
    assert 18 in waived and waived.size < 10
    whole = dense_metrics(problem, *rows, window=10**6)
    at_two = clearance_report(problem, *rows, steps=2)
    assert whole.clearance_shortfalls == at_two.shortfalls
    # The worst row (a tool sphere's) is short either side of samples 17 to 19, not between.
    t, ts = problem.t_s, np.asarray(at_two.shortfalls[0].t_s)

    def listed(*instants: float) -> list[bool]:
        return [bool(np.isclose(ts, x, rtol=0, atol=1e-9).any()) for x in instants]

    assert listed(0.5 * (t[16] + t[17]), t[19]) == [True, True]
    assert listed(t[17], 0.5 * (t[17] + t[18]), t[18], 0.5 * (t[18] + t[19])) == [False] * 4
    for window in (1, 2, 3, 5, 17, 18):
        assert dense_metrics(problem, *rows, window=window) == whole


def test_compiled_exact_distances_equal_the_per_state_function(moving, tmp_path):
    problem, _ = moving
    key = ClearanceKey.of(problem)
    compiled = ClearanceModel(problem.robot, key, compiler=StageCompiler(
        CompilerSettings(mode=Compilation.SYNC, cache_dir=tmp_path)))
    plain = ClearanceModel(problem.robot, key, compiler=StageCompiler(
        CompilerSettings(mode=Compilation.OFF, cache_dir=tmp_path)))
    rng = np.random.default_rng(5)
    n = problem.robot.n_joints
    states = np.hstack([rng.uniform(-3.0, 3.0, (30, 2 * n)), rng.uniform(-1.0, 1.0, (30, 3))])
    a, b = compiled.distances_m(problem, states), plain.distances_m(problem, states)
    assert compiled._exact is not None and compiled._exact._compiled
    assert plain._exact is not None and not plain._exact._compiled
    # The state by state evaluation of the exact rows, as a DM, is what both must give.
    f = plain.function(eps=0.0)
    par = obstacle_parameters(problem.environment.obstacles)
    values = np.hstack([np.asarray(f(x, par)) for x in states]).T
    sq = np.array([r.kind.value != "floor" for r in plain.rows])
    expected = (np.where(sq, np.sqrt(np.maximum(values, 0.0)), values)
                - (plain.required_m(problem) - plain.margins_m(problem)))
    np.testing.assert_array_equal(b, expected)
    np.testing.assert_allclose(a, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("chunk", [2, 256])
def test_batched_functions_share_their_unmapped_inputs_and_keep_matrix_outputs(chunk):
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 3)
    M = ca.vertcat(ca.horzcat(x[0], p[0]), ca.horzcat(x[1] * p[1], 0), ca.horzcat(p[2], 1))
    f = ca.Function("f", [x, p], [x[0] + x[1], M])
    xs, par = np.arange(10.0).reshape(5, 2), np.array([2.0, 3.0, 4.0])
    batched = Batched(f, shared=(1,), compiler=StageCompiler(CompilerSettings(
        mode=Compilation.OFF)), chunk=chunk)  # 5 points: whole chunks and a padded one
    s, m = batched(xs, par)
    assert s.shape == (5, 1) and m.shape == (5, 3, 2)
    for k, xk in enumerate(xs):
        sk, mk = f(xk, par)
        np.testing.assert_array_equal(s[k], np.asarray(sk).ravel())
        np.testing.assert_array_equal(m[k], np.asarray(mk))
    assert [y.shape for y in batched(xs[:0], par)] == [(0, 1), (0, 3, 2)]


def test_a_returned_plan_is_checked_by_its_dense_evaluation_alone(monkeypatch):
    def no_report(*args, **kwargs):
        raise AssertionError("the constrained instants were measured apart")

    evaluated = []

    def counted(*args, **kwargs):
        evaluated.append(args[0])
        return dense_metrics(*args, **kwargs)

    monkeypatch.setattr(solve, "clearance_report", no_report)
    monkeypatch.setattr(solve, "dense_metrics", counted)
    t, p, o = ellipse(n_samples=40)
    # the samples alone (at 0.5 s samples 'auto' plans again between them: a second plan)
    problem = PlanningProblem(t, p, o, cyclic=True, tracking=Tracking(between_samples="off"))
    r = solve.Planner().plan(problem)
    assert r.success, r.message
    assert evaluated == [problem]  # once: for the checks and for the returned metrics
    tr = r.trajectory
    d = dense_metrics(problem, tr.q_rad, tr.qdot_rad_s, tr.qddot_rad_s2, tr.base_pose_world,
                      tr.base_cmd)
    assert (r.metrics.clearance_min_m, r.metrics.clearance_pair) == (d.clearance_min_m,
                                                                     d.clearance_pair)


def test_a_background_compile_is_picked_up_by_a_later_evaluation(tmp_path):
    x = ca.SX.sym("x", 3)
    f = ca.Function("norms", [x], [ca.vertcat(ca.norm_2(x), ca.sumsqr(x))])
    compiler = StageCompiler(CompilerSettings(mode=Compilation.BACKGROUND, cache_dir=tmp_path))
    batched = Batched(f, compiler=compiler)
    xs = np.random.default_rng(6).normal(size=(300, 3))
    (first,) = batched(xs)
    assert not batched._compiled  # the virtual machine meanwhile
    compiler.wait()
    (second,) = batched(xs)
    assert batched._compiled
    np.testing.assert_allclose(second, first, rtol=1e-15, atol=0)
    np.testing.assert_allclose(first[:, 0], np.linalg.norm(xs, axis=1), rtol=1e-15)
