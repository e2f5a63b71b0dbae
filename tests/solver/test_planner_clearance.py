"""Collision-aware plans: the robot's own body, itself, the floor and obstacles of each shape.

Plans are judged twice: by the planner's own sphere model (``metrics.clearance_min_m``) and by
the independent exact check on the URDF's shapes (``evaluation.clearance``, coal at 1 kHz)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from app.convert import result_to_body
from evaluation.clearance import check_plan
from robots.frames import matrix_to_quat_xyzw
from robots.model import load_robot
from solver import FixedStart, PlanningProblem, Status, plan
from solver.clearance import (
    SOFTMIN_BETA,
    ClearanceKey,
    ClearanceModel,
    clearance_model,
    obstacle_distance_m,
    obstacle_parameters,
    start_in_obstacles,
)
from solver.problem import (
    Collision,
    Environment,
    Obstacle,
    ObstacleShape,
    OrientationMode,
    Weights,
)
from solver.trajectories import SEED_TRAJECTORIES
from solver.transcription import StructureKey

TOOL_DOWN = matrix_to_quat_xyzw(np.diag([1.0, -1.0, -1.0]))
TABLE = Obstacle(ObstacleShape.BOX, (1.2, 0.0, 0.35), size_m=(1.2, 0.8, 0.7))


def _edge_print(environment: Environment, robot: str = "ur5e_mir100_tool150"
                ) -> PlanningProblem:
    """The table example's path: 0.8 m along the table's near edge, nozzle down, rest to rest."""
    t = np.linspace(0.0, 20.0, 101)
    s = 0.5 - 0.5 * np.cos(np.pi * t / 20.0)
    p = np.column_stack([0.8 + 0.8 * s, np.full(t.size, -0.22),
                         0.72 + 0.03 * np.sin(8 * np.pi * s)])
    return PlanningProblem(t, p, np.repeat(TOOL_DOWN[None], t.size, axis=0),
                           robot=load_robot(robot), orientation=OrientationMode.TOOL_AXIS,
                           environment=environment)


def _exact(problem: PlanningProblem, result, environment: dict, **thresholds: float):
    _, body = result_to_body(result, problem)
    return check_plan(body, problem.robot.name, environment, **thresholds)


def test_a_print_beside_a_table_keeps_the_margin_from_it_everywhere() -> None:
    problem = _edge_print(Environment(obstacles=(TABLE,)))
    r = plan(problem)
    assert r.success, r.message
    m = r.metrics
    # The sphere model at samples and between them, the nozzle's task contact left out.
    assert m.clearance_min_m >= 0.02 - 1e-3, (m.clearance_min_m, m.clearance_pair)
    exact = _exact(problem, r, {"floor": True, "obstacles": [
        {"shape": "box", "center": [1.2, 0.0, 0.35], "size": [1.2, 0.8, 0.7], "yaw": 0.0}]},
        clearance_m=0.02, tool_clearance_m=-1.0)
    assert exact.ok, exact.violations[:3]


def _lane_obstacle(free: PlanningProblem, r_free, shape: ObstacleShape) -> Obstacle:
    """An obstacle in the free plan's base lane half way, on the side away from the path."""
    k = free.t_s.size // 2
    x, y, _ = r_free.base_pose_world[k]
    away = np.sign(y - free.positions_world_m[k, 1])
    if shape is ObstacleShape.CYLINDER:  # a pillar
        return Obstacle(shape, (float(x), float(y + 0.4 * away), 1.0), radius_m=0.1,
                        height_m=2.0)
    return Obstacle(shape, (float(x), float(y + 0.5 * away), 0.2), radius_m=0.2)  # a ball


@pytest.mark.parametrize("shape", [ObstacleShape.CYLINDER, ObstacleShape.SPHERE])
def test_the_base_drives_around_an_obstacle_in_its_lane(shape: ObstacleShape) -> None:
    free = _edge_print(Environment())
    r_free = plan(free)
    assert r_free.success, r_free.message
    obstacle = _lane_obstacle(free, r_free, shape)
    problem = dataclasses.replace(free, environment=Environment(obstacles=(obstacle,)))
    model = ClearanceModel(free.robot, ClearanceKey.of(problem))
    X_free = np.hstack([r_free.q_rad, r_free.qdot_rad_s, r_free.base_pose_world])
    assert model.distances_m(problem, X_free).min() < 0.0  # the free plan runs into it
    r = plan(problem)
    assert r.success, r.message
    assert r.metrics.clearance_min_m >= 0.02 - 1e-3
    spec = {"shape": shape.value, "center": list(obstacle.center_m), "radius": obstacle.radius_m}
    if shape is ObstacleShape.CYLINDER:
        spec["height"] = obstacle.height_m
    exact = _exact(problem, r, {"floor": True, "obstacles": [spec]}, clearance_m=0.02,
                   tool_clearance_m=-1.0)
    assert exact.ok, exact.violations[:3]


def test_a_path_inside_an_obstacle_fails_at_once_naming_the_obstacle_and_times() -> None:
    crate = Obstacle(ObstacleShape.BOX, (1.2, -0.2, 0.6), size_m=(2.4, 1.4, 1.2))
    problem = _edge_print(Environment(obstacles=(TABLE, crate)))
    r = plan(problem)
    assert r.status is Status.IN_COLLISION and not r.has_trajectory
    (why,) = r.diagnostics
    assert "obstacle 1" in why.message and why.kind == "in_collision"
    assert why.t_s[0] == pytest.approx(0.0) and why.value > why.limit > 0
    assert r.solve_time_s < 1.0


def test_a_fixed_start_inside_an_obstacle_fails_at_once_naming_the_start() -> None:
    # Its solve used to end infeasible on the limits and the drift, never naming the start.
    crate = Obstacle(ObstacleShape.BOX, (-1.0, 1.0, 0.5), size_m=(1.0, 1.0, 1.0))
    problem = dataclasses.replace(_edge_print(Environment(obstacles=(TABLE, crate))),
                                  start=FixedStart(base_pose_world=(-0.8, 1.0, 0.0)))
    r = plan(problem)
    assert r.status is Status.IN_COLLISION and not r.has_trajectory
    (why,) = r.diagnostics
    assert "start.base" in why.message and "obstacle 1" in why.message
    assert why.value > 0.1 and r.solve_time_s < 1.0
    clear = dataclasses.replace(problem, start=FixedStart(base_pose_world=(-1.0, -1.0, 0.0)))
    assert start_in_obstacles(clear) is None
    # Driven towards the crate 2 mm at a time, the base is first refused while still clear
    # of it, inside the 2 cm its rows keep: such a start cannot be left either.
    def at(x: float):
        return start_in_obstacles(
            dataclasses.replace(problem, start=FixedStart(base_pose_world=(x, 1.0, 0.0))))
    gap = next(d for d in map(at, np.arange(-2.4, -1.5, 0.002)) if d is not None)
    assert "closer than its 0.020 m of clearance" in gap.message and gap.value <= 0.02
    # A plan's own first state (joints too): its tool on the table is the task, not a
    # collision, as in the NLP.
    table_print = _edge_print(Environment(obstacles=(TABLE,)))
    table_print = dataclasses.replace(  # 2.5 cm lower: the nozzle starts 5 mm into the top
        table_print, positions_world_m=table_print.positions_world_m - [0.0, 0.0, 0.025])
    first = plan(table_print)
    assert first.success
    own = dataclasses.replace(table_print, start=FixedStart(
        base_pose_world=tuple(first.base_pose_world[0]), q_rad=tuple(first.q_rad[0])))
    assert model_waives_start(own) and start_in_obstacles(own) is None


def model_waives_start(problem: PlanningProblem) -> bool:
    """Whether the task waives a tool row at sample 0 (the tool at its work)."""
    return bool(clearance_model(problem.robot, ClearanceKey.of(problem))
                .task_contacts(problem)[0].any())


def test_a_plan_in_collision_names_the_pair_and_when() -> None:
    # A ball (r 8 cm) hung 25 cm above the stroke's middle (x = 1.2 m, t = 10 s): with the
    # 150 mm nozzle held vertical the wrist passes where the ball is, whatever the base does.
    # (A pillar beside the base's lane used to serve here, until the guesses got past it.)
    table = Obstacle(ObstacleShape.BOX, (1.2, 0.0, 0.35), size_m=(3.0, 0.8, 0.7))
    ball = Obstacle(ObstacleShape.SPHERE, (1.2, -0.22, 0.97), radius_m=0.08)
    # An iteration budget, not a time budget: the last iterate (and which arm sphere is
    # worst, wrist_2 or forearm) must not depend on the machine's load.
    problem = dataclasses.replace(_edge_print(Environment(obstacles=(table, ball))),
                                  max_solve_time_s=600.0, max_iterations=20)
    r = plan(problem)
    assert not r.success
    named = [d for d in r.diagnostics if d.kind in ("clearance", "binding_clearance")]
    assert named and "obstacle 1" in named[0].message, r.message
    assert named[0].value < 1e-2  # short of, or within 1 cm of, its margin
    t_s = np.asarray(named[0].t_s)
    assert t_s.size and np.all((t_s > 3.0) & (t_s < 17.0)) and np.any(abs(t_s - 10.0) <= 2.5)


def test_collision_off_builds_no_clearance_rows_and_still_reports_its_clearance() -> None:
    # With the earlier defaults (the thesis' +-pi, no bound on the base command steps, no
    # singularity margins): the NLP has no clearance rows, the plan still measures its
    # clearance.
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    lim = load_robot("ur5e_mir100").limits.override(q_min_rad=-np.pi, q_max_rad=np.pi,
                                                    base_ramp_error_m=float("inf"))
    problem = PlanningProblem(t, p, o, cyclic=True, collision=Collision(enabled=False),
                              limits=lim, weights=Weights(singularity=0.0))
    assert StructureKey.of(problem).clearance == ClearanceKey()
    r = plan(problem)
    assert r.success
    assert r.metrics.clearance_min_m is not None and r.metrics.clearance_pair


def test_a_single_clearance_group_plans_with_the_floor_off() -> None:
    # The floor off and no obstacles leave one group (the robot's own body): its midpoint
    # rows' nonzeros came as a row, and building the Jacobian raised (a 500 over HTTP).
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    problem = PlanningProblem(t, p, o, cyclic=True, environment=Environment(floor=False))
    assert len(clearance_model(problem.robot, ClearanceKey.of(problem)).groups()) == 1
    r = plan(problem)
    assert r.success, r.message
    assert r.metrics.clearance_min_m >= 0.0  # its own links: the self margin, 0


@pytest.mark.parametrize("shape, kwargs, point, expected", [
    (ObstacleShape.BOX, {"size_m": (2.0, 1.0, 1.0), "yaw_rad": np.pi / 2}, (0.0, 1.5, 0.0), 0.5),
    (ObstacleShape.SPHERE, {"radius_m": 0.5}, (0.0, 0.0, 2.0), 1.5),
    (ObstacleShape.CYLINDER, {"radius_m": 0.5, "height_m": 2.0}, (1.5, 0.0, 2.0), np.sqrt(2.0)),
])
def test_obstacle_distances_are_exact(shape, kwargs, point, expected) -> None:
    o = Obstacle(shape, (0.0, 0.0, 0.0), **kwargs)
    assert obstacle_distance_m(o, np.array([point]))[0] == pytest.approx(expected, abs=1e-12)


def test_the_smooth_nlp_rows_never_claim_more_room_than_there_is() -> None:
    # A random cloud of states near a box, sphere and cylinder: the soft-minimum group value
    # (what the NLP keeps >= 0) is never above the exact smallest slack of its rows.
    kin = load_robot("ur5e_mir100")
    env = Environment(obstacles=(
        Obstacle(ObstacleShape.BOX, (0.8, 0.3, 0.5), size_m=(0.4, 0.3, 0.2), yaw_rad=0.4),
        Obstacle(ObstacleShape.SPHERE, (0.2, -0.7, 1.0), radius_m=0.2),
        Obstacle(ObstacleShape.CYLINDER, (-0.9, 0.4, 0.8), radius_m=0.15, height_m=1.6)))
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    problem = PlanningProblem(t, p, o, cyclic=True, robot=kin, environment=env)
    model = ClearanceModel(kin, ClearanceKey.of(problem))
    rng = np.random.default_rng(3)
    states = np.zeros((200, 15))
    states[:, :6] = rng.uniform(-np.pi, np.pi, (200, 6))
    states[:, 12:] = rng.uniform([-0.5, -0.5, -np.pi], [0.5, 0.5, np.pi], (200, 3))
    par = model.nlp_parameters(problem)
    groups = np.asarray(model.nlp_function().map(200)(states.T, par)).T
    slack = model.distances_m(problem, states) - model.margins_m(problem)  # gap less margin
    for g, idx in enumerate(model.groups()):
        assert np.all(groups[:, g] <= slack[:, idx].min(axis=1) + 1e-9)
    assert obstacle_parameters(env.obstacles).size == 30


def test_the_soft_minimum_curvature_is_the_exact_hessian_less_the_rows_own() -> None:
    # At random states with a random multiplier per group (<= 0: rows at their lower bound),
    # the curvature the Hessian gets equals lam * hess(softmin) - lam * sum_i p_i hess(s_i)
    # (CasADi's own second derivatives), and is positive semidefinite.
    kin = load_robot("ur5e_mir100")
    env = Environment(obstacles=(
        Obstacle(ObstacleShape.BOX, (0.8, 0.3, 0.5), size_m=(0.4, 0.3, 0.2), yaw_rad=0.4),
        Obstacle(ObstacleShape.CYLINDER, (-0.9, 0.4, 0.8), radius_m=0.15, height_m=1.6)))
    t, p, o = SEED_TRAJECTORIES["ellipse"]()
    problem = PlanningProblem(t, p, o, cyclic=True, robot=kin, environment=env)
    model = ClearanceModel(kin, ClearanceKey.of(problem))
    x = ca.SX.sym("x", 15)
    par = ca.SX.sym("par", model.n_nlp_par)
    lam = ca.SX.sym("lam", model.n_groups)
    softmin = model.nlp_function()(x, par)
    slack = model._slacks(x, par)
    weights = ca.SX.sym("w", model.n_rows)  # p_i * lam_g per row, frozen
    f = ca.Function("f", [x, par, lam, weights], [
        ca.hessian(ca.dot(lam, softmin), x)[0], ca.hessian(ca.dot(weights, slack), x)[0],
        model.softmin_curvature(x, par, lam, x), slack])
    rng = np.random.default_rng(5)
    values = model.nlp_parameters(problem)
    for _ in range(5):
        xv = np.zeros(15)
        xv[:6] = rng.uniform(-np.pi, np.pi, 6)
        xv[12:] = rng.uniform([-0.5, -0.5, -np.pi], [0.5, 0.5, np.pi])
        lv = -rng.uniform(0.1, 2.0, model.n_groups)
        s = np.asarray(f(xv, values, lv, np.zeros(model.n_rows))[3]).ravel()
        w = np.zeros(model.n_rows)
        for g, idx in enumerate(model.groups()):
            e = np.exp(-SOFTMIN_BETA * (s[idx] - s[idx].min()))
            w[idx] = lv[g] * e / e.sum()
        H_exact, H_rows, H_ours, _ = (np.asarray(v) for v in f(xv, values, lv, w))
        scale = 1.0 + np.abs(H_exact).max()
        assert np.abs(H_exact - H_rows - H_ours).max() <= 1e-9 * scale
        assert np.linalg.eigvalsh(H_ours).min() >= -1e-9 * scale
