"""The initial guess beside obstacles: the base on the free side of the path and out of the
obstacles while the IK reaches over them (solver/guess.py)."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.generate import generate_case, generate_cases
from robots.frames import rotate_xy
from robots.model import load_robot
from solver.clearance import clearance_model, measured_key, worst_shortfall_m
from solver.guess import (
    _base_pushes,
    _body_circles,
    _footprint_push,
    _ik_residual,
    _IKEvaluator,
    _nominal_offset_base,
    _on_free_side,
    _penetration_m,
    _pushed_clear,
    _start_side_vote,
    guess_strategies,
    initial_guess,
)
from solver.problem import (
    Environment,
    FixedStart,
    Obstacle,
    ObstacleShape,
    OrientationMode,
    PlanningProblem,
)
from solver.result import Strategy
from solver.solve import plan
from solver.tuning import TUNING

TABLE = Obstacle(ObstacleShape.BOX, (0.0, 0.0, 0.35), size_m=(1.6, 0.7, 0.7))
TOOL_DOWN_XYZW = (1.0, 0.0, 0.0, 0.0)  # tool z pointing at the floor


def _table_problem(y_m: float, direction: float = 1.0, n: int = 41) -> PlanningProblem:
    """A tool-down stroke along the table's length, 3 cm above its top at world y = y_m
    (the table's long edges at y = +-0.35 m), drawn in ``direction`` (+-1) along x."""
    s = np.linspace(-0.5, 0.5, n) * direction
    p = np.column_stack([s, np.full(n, y_m), np.full(n, 0.73)])
    return PlanningProblem(t_s=np.linspace(0.0, 10.0, n), positions_world_m=p,
                           orientations_xyzw=np.tile(TOOL_DOWN_XYZW, (n, 1)),
                           robot=load_robot("ur5e_mir100"), orientation=OrientationMode.TOOL_AXIS,
                           environment=Environment(obstacles=(TABLE,)))


@pytest.mark.parametrize("direction", [1.0, -1.0])
@pytest.mark.parametrize(("strategy", "miss_m"), [(Strategy.LINE, 5e-3), (Strategy.PARK, 0.02)])
def test_a_guess_over_a_table_stands_beside_it_and_reaches_the_path(
        direction: float, strategy: Strategy, miss_m: float) -> None:
    # Either way round, the base must stand beyond the near long edge (y > 0.35 m), not under
    # the top, and the arm reach the targets from there (a parked base the ends of a 1 m
    # stroke only nearly).
    problem = _table_problem(0.15, direction)
    g = initial_guess(problem, strategy)
    base = g.X[:, -3:]
    assert np.max(np.linalg.norm(_base_pushes(problem, base), axis=1)) < 1e-3
    assert np.all(base[:, 1] > 0.35)
    assert np.max(g.ik_error_m) < miss_m


def test_a_path_above_a_table_drives_along_it_first() -> None:
    assert guess_strategies(_table_problem(0.15))[0] is Strategy.LINE
    free = _table_problem(0.15)
    free.environment = Environment()
    assert guess_strategies(free)[0] is Strategy.FOLLOW


def test_of_a_base_path_and_its_mirror_the_one_out_of_the_obstacle_is_kept() -> None:
    problem = _table_problem(0.15)
    n = problem.n_intervals + 1
    inside = (np.zeros(n), np.tile([0.0, -0.2], (n, 1)))  # under the top
    beside = (np.full(n, np.pi), np.tile([0.0, 0.8], (n, 1)))
    assert _penetration_m(problem, *inside) > 0.1 and _penetration_m(problem, *beside) == 0.0
    assert _on_free_side(problem, None, inside, beside) is beside
    assert _on_free_side(problem, None, beside, inside) is beside
    # a tool leaning 30 deg decides the side itself
    leaning = np.tile([0.5, 0.0], (n, 1))
    assert _on_free_side(problem, leaning, inside, beside) is inside


def test_base_pushes_are_each_poses_deepest_body_circle_out_of_every_obstacle() -> None:
    pillar = Obstacle(ObstacleShape.CYLINDER, (1.0, 0.0, 1.0), radius_m=0.1, height_m=2.0)
    ball = Obstacle(ObstacleShape.SPHERE, (0.0, 0.9, 0.2), radius_m=0.3)
    problem = _table_problem(0.15)
    problem.environment = Environment(obstacles=(TABLE, pillar, ball))
    base = np.array([[0.8, 0.0, 0.3], [-3.0, 0.0, 0.0], [0.2, 1.0, -1.2], [0.0, -0.5, 2.0]])
    push = _base_pushes(problem, base)
    centres, _, need = _body_circles(problem)
    for k, pose in enumerate(base):  # one circle and one obstacle at a time
        xy = pose[:2] + np.array([[np.cos(pose[2]) * c[0] - np.sin(pose[2]) * c[1],
                                   np.sin(pose[2]) * c[0] + np.cos(pose[2]) * c[1]]
                                  for c in centres])
        moves = [_footprint_push(o, xy, centres[:, 2], need)
                 for o in problem.environment.obstacles]
        deepest = max((m for ms in moves for m in ms), key=np.linalg.norm)
        assert push[k] == pytest.approx(deepest, abs=1e-12)
    assert np.allclose(push[1], 0.0) and np.linalg.norm(push[0]) > 0.1
    clear = _pushed_clear(problem, base)
    assert np.max(np.linalg.norm(_base_pushes(problem, clear), axis=1)) <= 1e-3


def _shortfall_m(problem: PlanningProblem, X: np.ndarray) -> float:
    return worst_shortfall_m(clearance_model(problem.robot, measured_key(problem)), problem, X)


@pytest.mark.parametrize(("z_m", "mode"), [(0.42, OrientationMode.FULL),
                                           (0.5, OrientationMode.FULL),
                                           (0.36, OrientationMode.TOOL_AXIS),
                                           (0.6, OrientationMode.TOOL_AXIS)])
def test_a_low_tool_down_path_is_guessed_with_the_arm_clear_of_the_top_module(
        z_m: float, mode: OrientationMode) -> None:
    # From the nominal posture alone these guesses put the arm 43-106 mm inside the top
    # module's margin (as in lane cases 015, 023): the guess must be within the 5 mm the
    # planner accepts for a first guess.
    n = 41
    p = np.column_stack([np.linspace(0.0, 2.0, n), np.full(n, 1.0), np.full(n, z_m)])
    problem = PlanningProblem(t_s=np.linspace(0.0, 20.0, n), positions_world_m=p,
                              orientations_xyzw=np.tile(TOOL_DOWN_XYZW, (n, 1)),
                              robot=load_robot("ur5e_mir100"), orientation=mode)
    g = initial_guess(problem, Strategy.FOLLOW)
    assert np.max(g.ik_error_m) < 2e-3
    assert _shortfall_m(problem, g.X) <= TUNING.guess_collision_m


def _line_with_start(heading_deg: float) -> PlanningProblem:
    """A tool-down 2 m stroke along +x at 0.7 m, from a fixed base pose at ``heading_deg``
    to the stroke, placed where the arm's nominal posture holds the first target."""
    n = 101
    p = np.column_stack([np.linspace(0.0, 2.0, n), np.zeros(n), np.full(n, 0.7)])
    robot = load_robot("ur5e_mir100")
    phi = np.radians(heading_deg)
    base = p[0, :2] - rotate_xy(np.array([phi]), _nominal_offset_base(robot, p[:1, 2]))[0]
    return PlanningProblem(np.linspace(0.0, 20.0, n), p, np.tile(TOOL_DOWN_XYZW, (n, 1)),
                           robot=robot, max_solve_time_s=30.0,
                           start=FixedStart(base_pose_world=(*base, float(phi))))


@pytest.mark.parametrize("heading_deg", [-135.0, 180.0, 90.0])
def test_a_fixed_start_across_the_path_is_guessed_on_its_own_side_and_plans(
        heading_deg: float) -> None:
    # Before the start's side decided the follow heading, the guess put the base on the
    # path's other side: -135 ended at the iteration budget, 180 took 78 iterations and 90
    # 93 after two failed guesses (now 28-36 iterations, the first guess).
    problem = _line_with_start(heading_deg)
    start_y = problem.start.base_pose_world[1]
    guess = initial_guess(problem, Strategy.FOLLOW)
    assert np.all(np.sign(guess.X[:, -2]) == np.sign(start_y))  # never crosses under the tool
    assert plan(problem).success


def test_the_start_side_vote_is_positive_for_a_base_right_of_the_heading() -> None:
    problem = _line_with_start(0.0)  # the nominal posture reaches left: the base is at y < 0
    assert _start_side_vote(problem, 0.0) > 0.3
    assert _start_side_vote(problem, np.pi) < -0.3


def test_a_fixed_start_folded_close_to_its_first_target_is_reached_by_the_guess() -> None:
    # Robustness case 000: a helix from a base 0.32 m from its first target, facing 47 deg
    # across the path; the path-wide IKs stalled 5-18 cm short at t = 0 from every seed and
    # the plan ended at its iteration budget (it now solves in 92 iterations).
    problem = generate_cases(1)[0].problem()
    assert problem.start is not None and problem.start.q_rad is None
    guess = initial_guess(problem, Strategy.FOLLOW)
    assert guess.ik_error_m[0] < 2e-3
    np.testing.assert_allclose(guess.X[0, -3:], problem.start.base_pose_world, atol=1e-9)


def _circle_with_start(heading_deg: float, n: int = 101) -> PlanningProblem:
    """A cyclic tool-down circle (radius 1 m at 0.7 m, 20 s a lap) from a fixed base pose at
    ``heading_deg`` to the path's start tangent (+y), where the nominal posture holds the
    first target."""
    a = np.linspace(0.0, 2 * np.pi, n)
    p = np.column_stack([np.cos(a), np.sin(a), np.full(n, 0.7)])
    robot = load_robot("ur5e_mir100")
    phi = np.pi / 2 + np.radians(heading_deg)
    base = p[0, :2] - rotate_xy(np.array([phi]), _nominal_offset_base(robot, p[:1, 2]))[0]
    return PlanningProblem(np.linspace(0.0, 20.0, n), p, np.tile(TOOL_DOWN_XYZW, (n, 1)),
                           robot=robot, cyclic=True,
                           start=FixedStart(base_pose_world=(*base, float(phi))))


@pytest.mark.parametrize("heading_deg", [90.0, -120.0])
def test_a_cyclic_guess_from_a_fixed_start_turns_back_to_it_before_the_end(
        heading_deg: float) -> None:
    # A cyclic plan ends where it starts: the guess used to blend the start pose in at t = 0
    # only and jump back to it in the last interval (here 0.42-0.60 m and 50-64 deg in
    # 0.2 s, ten times its first step; robustness case 052: 0.57 m and 79 deg in 0.59 s).
    problem = _circle_with_start(heading_deg)
    g = initial_guess(problem, Strategy.FOLLOW)
    base = g.X[:, -3:]
    step_xy = np.linalg.norm(np.diff(base[:, :2], axis=0), axis=1)
    step_phi = np.abs(np.diff(base[:, 2]))
    # 0.22 rad at 90 deg: the last of a fixed tool's reversal turns (solver.guess
    # _eased_reversals; this lap of 20 s has two, each pi in 5 s, 0.29 rad a sample at most).
    assert step_phi[-1] < 0.25 and step_xy[-1] < 0.2
    np.testing.assert_allclose(base[-1, :2], base[0, :2], atol=1e-9)


def test_a_fixed_start_facing_back_along_a_wall_path_keeps_its_side_and_plans() -> None:
    # Robustness case 104: a wall raster (tool horizontal) from a base 162 deg across the
    # path, standing on the side the tool points to. The tool's side put the guess's base
    # across the path, turned 162 deg with the arm in the top module (114 mm) and the plan
    # ended at its time budget; on the start's side the base turns 18 deg and the plan
    # solves (69 iterations, refined from a plan of 153 samples).
    case = generate_case(104, scene=False)
    problem = case.problem()
    assert problem.start is not None and case.params["fixed_start_across"]
    start_phi = problem.start.base_pose_world[2]
    g = initial_guess(problem, Strategy.FOLLOW)
    assert np.max(np.abs(g.X[:, -1] - start_phi)) < np.radians(60.0)
    assert plan(problem).success


@pytest.mark.parametrize("mode", [OrientationMode.FULL, OrientationMode.TOOL_AXIS])
def test_the_ik_evaluator_gives_the_pose_residual_and_its_jacobian_at_every_sample(
        mode: OrientationMode) -> None:
    """The batched IK's evaluator (chunks of 128, compiled when the process compiles) against
    the pose residual evaluated sample by sample, and its Jacobian against finite differences,
    on the path's 150 samples and on one."""
    kin = load_robot("ur5e_mir100")
    rng = np.random.default_rng(4)
    K = 150
    Z = np.column_stack([rng.uniform(-1, 1, (K, 3)), rng.uniform(-3, 3, (K, kin.n_joints))])
    p_ref = rng.uniform(-1, 1, (K, 3))
    R_cols = rng.uniform(-1, 1, (K, 9))
    f = _ik_residual(kin, mode)
    r, J = _IKEvaluator(kin, mode, p_ref, R_cols)(Z)
    for k in (0, 77, K - 1):
        r_k, J_k = (np.asarray(y) for y in f(Z[k], p_ref[k], R_cols[k]))
        np.testing.assert_allclose(r[k], r_k.ravel(), atol=1e-12)
        np.testing.assert_allclose(J[k], J_k, atol=1e-12)
        dz = np.zeros(Z.shape[1])
        dz[5] = 1e-6
        r_plus = np.asarray(f(Z[k] + dz, p_ref[k], R_cols[k])[0]).ravel()
        np.testing.assert_allclose((r_plus - r_k.ravel()) / 1e-6, J[k][:, 5], atol=1e-5)
    one = _IKEvaluator(kin, mode, p_ref[:1], R_cols[:1])
    r1, J1 = one(Z[0])
    np.testing.assert_allclose(r1[0], r[0], atol=1e-12)
    np.testing.assert_allclose(J1[0], J[0], atol=1e-12)
    one.set_targets(p_ref[77], R_cols[77])
    np.testing.assert_allclose(one(Z[77])[0][0], r[77], atol=1e-12)
