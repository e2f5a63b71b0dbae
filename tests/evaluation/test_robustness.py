"""Robustness of the planner on generated cases: property tests, generator checks, unreachables.

The Hypothesis tests plan small problems (at most 60 samples), a bounded number of examples,
derandomised so CI sees the same examples every run; the whole module takes about a minute.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bench.robustness import Replay, exact_clearance, run_case, summarise_fidelity
from evaluation.generate import (
    ACROSS_RANGE_M,
    DURATION_RANGE_S,
    FLOOR_HEIGHTS_M,
    HELIX_HEIGHTS_M,
    LANE_GAP_M,
    LANE_HEIGHTS_M,
    LOOP_OBSTACLE_CLEARANCE_M,
    LOW_HEIGHTS_M,
    REACHABLE_KINDS,
    SAMPLES_RANGE,
    SCENE_KINDS,
    TABLE_BORDER_M,
    TABLE_GAP_M,
    TABLE_HEIGHT_M,
    TOOL_ACCEL_RANGE,
    TOOL_SPEED_RANGE,
    UNREACHABLE_KINDS,
    WALL_HEIGHTS_M,
    Case,
    environment_from_json,
    generate_case,
    generate_cases,
)
from evaluation.recheck import plan_violations, world_ee
from solver import OrientationMode, PlanningProblem, ProblemError, Status, Tracking, plan
from solver.clearance import obstacle_distance_m
from solver.solve import HELD_ADOPTED, HELD_FAILED, HELD_REFUSED, HELD_SKIPPED

SMALL = settings(max_examples=14, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow])


def _assert_plan_or_typed_failure(problem, r) -> None:
    assert isinstance(r.status, Status)
    if r.success:
        assert r.status in (Status.SOLVED, Status.SOLVED_ACCEPTABLE)
        assert plan_violations(r.problem, r) == []  # its samples, any inserted too
    else:
        assert r.status is not Status.SOLVED
        assert r.message.strip(), "a failure must say why"
        assert all(d.kind and d.message for d in r.diagnostics)
        if r.status in (Status.MAX_ITERATIONS, Status.TIME_LIMIT):
            # A budget stop whose last iterate happens to pass every check carries no
            # diagnostic (reported to the core); its message must still name the budget.
            assert "budget" in r.message, r.message
        else:
            assert r.diagnostics, f"a failure must carry a diagnostic: {r.status} {r.message}"


@SMALL
@given(seed=st.integers(0, 10**6), kind=st.sampled_from(REACHABLE_KINDS),
       n=st.integers(20, 60), duration=st.floats(5.0, 15.0),
       across=st.floats(0.3, 1.5), mode=st.sampled_from(list(OrientationMode)),
       fixed=st.booleans())
def test_a_generated_small_case_plans_and_passes_the_recheck_or_fails_with_a_reason(
        seed, kind, n, duration, across, mode, fixed) -> None:
    case = generate_case(seed, kind=kind, n_samples=n, duration_s=duration, across_m=across,
                         orientation=mode, fixed_start=fixed)
    problem = case.problem(max_solve_time_s=20.0)
    r = plan(problem)
    _assert_plan_or_typed_failure(problem, r)


@SMALL
@given(seed=st.integers(0, 10**6), kind=st.sampled_from(REACHABLE_KINDS),
       n=st.integers(20, 50), lift=st.floats(-0.4, 1.2), tol_mm=st.floats(0.1, 10.0),
       ori_tol=st.floats(0.1, 5.0), iters=st.integers(5, 400))
def test_any_valid_spec_yields_a_rechecked_plan_or_a_typed_failure(
        seed, kind, n, lift, tol_mm, ori_tol, iters) -> None:
    """Perturbed specs: heights lifted (possibly out of reach), other tolerances, small
    iteration budgets. Invalid specs must be refused with a ProblemError naming the field."""
    case = generate_case(seed, kind=kind, n_samples=n, duration_s=10.0, across_m=0.8,
                         fixed_start=False)
    p = case.positions_world_m + np.array([0.0, 0.0, lift])
    try:
        problem = case.problem(
            positions_world_m=p, max_iterations=iters, max_solve_time_s=20.0,
            tracking=Tracking(position_tolerance_m=tol_mm * 1e-3,
                              orientation_tolerance_deg=ori_tol))
    except ProblemError as err:  # pragma: no cover - the perturbations keep specs valid
        assert err.field and err.reason
        return
    r = plan(problem)
    _assert_plan_or_typed_failure(problem, r)


def _same(a: Case, b: Case) -> bool:
    return (a.to_json() == b.to_json())


@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_the_generator_is_deterministic_per_seed(seed: int) -> None:
    a, b = generate_case(seed), generate_case(seed)
    assert _same(a, b)
    assert np.array_equal(a.positions_world_m, b.positions_world_m)
    assert not _same(a, generate_case(seed + 1))
    suite_a = generate_cases(12, seed=seed)
    suite_b = generate_cases(12, seed=seed)
    assert [c.to_json() for c in suite_a] == [c.to_json() for c in suite_b]
    assert [c.case_id for c in suite_a] != [c.case_id for c in generate_cases(12, seed=seed + 1)]


def test_a_case_survives_a_json_round_trip(tmp_path) -> None:
    case = generate_case(3, kind="floor_polygon", fixed_start=True, n_samples=60)
    case.save(tmp_path / "c.json")
    again = Case.load(tmp_path / "c.json")
    assert again.to_json() == case.to_json()
    assert np.array_equal(again.problem().positions_world_m, case.problem().positions_world_m)


def test_generated_cases_stay_inside_the_documented_envelope() -> None:
    cases = [c for c in generate_cases(60, seed=4) if c.expect == "reachable"]
    kinds = {c.kind for c in cases}
    assert len(kinds) >= 8
    assert {c.orientation for c in cases} == set(OrientationMode)
    assert any(c.cyclic for c in cases) and any(not c.closed for c in cases)
    assert any(c.start is not None for c in cases)
    for c in cases:
        z = c.positions_world_m[:, 2]
        lo, hi = {"wall": WALL_HEIGHTS_M, "floor": FLOOR_HEIGHTS_M, "low": LOW_HEIGHTS_M,
                  "lane": LANE_HEIGHTS_M,
                  "table": (TABLE_HEIGHT_M[0], TABLE_HEIGHT_M[1] + 0.06)}.get(
            c.kind.split("_")[0], HELIX_HEIGHTS_M)
        assert lo - 1e-9 <= z.min() and z.max() <= hi + 1e-9, c.case_id
        assert SAMPLES_RANGE[0] <= c.n_samples <= SAMPLES_RANGE[1]
        duration = c.t_s[-1] - c.t_s[0]
        assert DURATION_RANGE_S[0] - 1e-9 <= duration <= DURATION_RANGE_S[1] + 1e-9
        assert c.params["across_m"] <= ACROSS_RANGE_M[1] + 0.05, c.case_id
        assert c.params["peak_speed_m_s"] <= TOOL_SPEED_RANGE[1] + 1e-6, c.case_id
        assert c.params["peak_accel_m_s2"] <= math.sqrt(2) * TOOL_ACCEL_RANGE[1] + 0.05, \
            c.case_id
        c.problem()  # a valid spec (cyclic ones are closed)
        if c.start is not None:
            base = np.array(c.start.base_pose_world)
            assert np.linalg.norm(base[:2] - c.positions_world_m[0, :2]) <= 0.8
            if c.start.q_rad is not None:
                p, _ = world_ee("ur5e_mir100", np.array(c.start.q_rad), base)
                assert np.linalg.norm(p - c.positions_world_m[0]) < 1e-4


@pytest.mark.parametrize("kind", UNREACHABLE_KINDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unreachable_cases_come_back_unreachable_with_the_offending_time_stamps(
        kind: str, seed: int) -> None:
    case = generate_case(seed, kind=kind, n_samples=int(40 + 30 * seed))
    assert case.expect == "unreachable" and case.unreachable_t_s
    r = plan(case.problem())
    assert not r.success
    assert r.status is Status.UNREACHABLE, r.message
    diag = next(d for d in r.diagnostics if d.kind == "unreachable")
    assert diag.t_s == pytest.approx(case.unreachable_t_s[:50])
    assert f"{case.unreachable_t_s[0]:.3f}" in r.message


def test_adding_scenes_leaves_the_plain_cases_as_they_were() -> None:
    plain = generate_cases(16, seed=2, scene_fraction=0.0)
    mixed = generate_cases(16, seed=2)
    scenes = [i for i, c in enumerate(mixed) if c.environment is not None]
    assert scenes and len(scenes) < len(mixed)
    assert all(mixed[i].kind in SCENE_KINDS for i in scenes)
    for i, c in enumerate(mixed):
        if i not in scenes:
            assert c.to_json() == plain[i].to_json(), c.case_id
    assert all(c.environment is None for c in plain)


def test_a_scene_case_survives_a_json_round_trip_with_its_obstacles(tmp_path) -> None:
    case = generate_case(5, kind="lane_spline", n_samples=60)
    assert case.environment is not None and case.environment["obstacles"]
    case.save(tmp_path / "c.json")
    again = Case.load(tmp_path / "c.json")
    assert again.to_json() == case.to_json()
    env = again.problem().environment
    assert env.floor and len(env.obstacles) == len(case.environment["obstacles"])
    assert env == environment_from_json(case.environment)


def _horizontal_gap_m(obstacle: dict, xy: np.ndarray) -> float:
    """Smallest horizontal distance from the path's floor points to the obstacle's footprint
    (the obstacle made a tall prism round the floor plane, measured by the planner's code)."""
    tall = dict(obstacle, center=[*obstacle["center"][:2], 0.0])
    if "height" in tall:
        tall["height"] = 100.0
    if "size" in tall:
        tall["size"] = [*obstacle["size"][:2], 100.0]
    flat = environment_from_json({"obstacles": [tall]}).obstacles[0]
    return float(obstacle_distance_m(flat, np.column_stack([xy, np.zeros(len(xy))])).min())


@pytest.mark.parametrize("seed", range(6))
def test_lane_obstacles_keep_off_the_path_and_leave_one_side_free(seed: int) -> None:
    for kind, least_m in (("lane_spline", LANE_GAP_M[0]), ("lane_loop", LOOP_OBSTACLE_CLEARANCE_M)):
        case = generate_case(seed, kind=kind, n_samples=80)
        xy = case.positions_world_m[:, :2]
        obstacles = case.environment["obstacles"]
        assert 1 <= len(obstacles) <= 4, case.case_id
        for o in obstacles:
            assert _horizontal_gap_m(o, xy) >= least_m - 1e-3, (case.case_id, o)
    # one side of an open lane path has no obstacle at all: every obstacle's centre lies on the
    # side the generator drew, seen from the path's centre line
    case = generate_case(seed, kind="lane_spline", n_samples=80)
    side = case.params["obstacle_side"]
    d = np.diff(case.positions_world_m[[0, -1], :2], axis=0)[0]
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    mid = case.positions_world_m[:, :2].mean(axis=0)
    offsets = [float(normal @ (np.asarray(o["center"][:2]) - mid))
               for o in case.environment["obstacles"]]
    assert all(side * v > 0 for v in offsets), offsets


@pytest.mark.parametrize("kind", ["table_top", "table_edge"])
@pytest.mark.parametrize("seed", range(4))
def test_table_paths_run_just_above_the_top(kind: str, seed: int) -> None:
    case = generate_case(seed, kind=kind, n_samples=80)
    (table,) = case.environment["obstacles"]
    top_m = table["center"][2] + table["size"][2] / 2
    gap = case.positions_world_m[:, 2] - top_m
    assert np.all(gap >= TABLE_GAP_M[0] - 1e-9) and np.all(gap <= TABLE_GAP_M[1] + 0.01)
    assert case.orientation in (OrientationMode.FULL, OrientationMode.TOOL_AXIS)
    c, s = math.cos(table["yaw"]), math.sin(table["yaw"])
    rel = case.positions_world_m[:, :2] - np.asarray(table["center"][:2])
    local = np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
    half = np.asarray(table["size"][:2]) / 2
    if kind == "table_top":
        # the request rounds the table's centre and yaw to 0.1 mm and 1e-4 rad
        assert np.all(np.abs(local) <= half - TABLE_BORDER_M + 1e-3)
    else:  # within 6 cm inside or 3 cm outside a long edge, and along it
        edge = np.abs(local[:, 1]) - half[1]
        assert np.all(edge >= -0.06 - 0.04) and np.all(edge <= 0.03 + 0.04)
        assert np.all(np.abs(local[:, 0]) <= half[0])


def test_low_paths_stay_inside_the_collision_aware_envelope() -> None:
    for seed in range(6):
        for kind in ("low_ellipse", "low_fourier", "low_spline"):
            z = generate_case(seed, kind=kind, n_samples=60).positions_world_m[:, 2]
            assert LOW_HEIGHTS_M[0] - 1e-9 <= z.min() and z.max() <= LOW_HEIGHTS_M[1] + 1e-9


def test_a_lane_case_plans_clear_of_its_obstacles_by_the_exact_check() -> None:
    case = generate_case(2, kind="lane_spline", n_samples=60, duration_s=10.0)
    assert len(case.environment["obstacles"]) == 4
    row = run_case(case, max_solve_time_s=60.0)
    assert row["success"], row["message"]
    assert row["clearance"]["passed"], row["clearance"]["summary"]
    assert row["clearance"]["n_times"] >= 10_000  # 1 kHz over 10 s
    assert "obstacle" in row["clearance"]["by_kind"]
    assert row["solved"]


def test_the_exact_check_fails_a_plan_that_runs_through_an_obstacle() -> None:
    case = generate_case(1, kind="floor_ellipse", n_samples=40, duration_s=10.0,
                         fixed_start=False)
    problem = case.problem(max_solve_time_s=30.0)
    r = plan(problem)
    assert r.success, r.message
    mid = r.ee_position_world_m[len(r.t_s) // 2]
    # a ball the planner never heard of, round the tool at mid-path
    case.environment = {"floor": True, "obstacles": [
        {"shape": "sphere", "center": [float(v) for v in mid], "radius": 0.15}]}
    check = exact_clearance(case, problem, r)
    assert not check["passed"]
    assert check["worst_violations"][0]["b"] == "obstacle[0]"
    assert check["min_clearance_m"] < 0.0


def _fidelity_row(case_id: str, between_mm: float, advised: bool, wrist: float,
                  wrist_advised: bool) -> dict:
    return {"case_id": case_id, "success": True, "solved": not (wrist < 0.15 and not wrist_advised),
            "between": {"position_error_max_m": between_mm * 1e-3,
                        "orientation_error_max_deg": 0.4, "position_tolerance_m": 1e-3,
                        "orientation_tolerance_deg": 0.5, "advised": advised},
            "singularity": {"wrist_margin_min": wrist, "elbow_margin_min": 0.9,
                            "manipulability_min": 0.01, "wrist_advised": wrist_advised,
                            "elbow_advised": False}}


def test_the_fidelity_summary_counts_plans_beyond_twice_the_tolerance_and_whether_they_say_so(
        ) -> None:
    rows = [_fidelity_row("a", 1.5, False, 0.5, False),
            _fidelity_row("b", 3.0, True, 0.05, True),
            _fidelity_row("c", 2.5, False, 0.10, False),
            {"case_id": "d", "success": False, "solved": False}]
    s = summarise_fidelity(rows)
    assert s["plans"] == 3 and s["between_within_2x_tolerance"] == 1
    assert s["between_beyond_2x_cases"] == ["b", "c"] and s["between_beyond_2x_advised"] == 1
    assert s["between_position_error_over_tolerance_max"] == 3.0
    # c is under the margin without saying so: the re-check fails it, the summary counts it
    assert s["wrist_margin_at_least"] == 1 and s["wrist_below_advised"] == 1


def test_the_fidelity_summary_tells_what_auto_did_with_a_plan_that_strayed_between_samples(
        ) -> None:
    rows = [_fidelity_row(c, 1.5, False, 0.5, False) for c in "abcde"]
    rows[0]["message"] = f"planned 40 samples ... [{HELD_ADOPTED}]"
    rows[1]["message"] = f"planned 40 samples ... [{HELD_REFUSED} the wrist singularity (...)]"
    rows[2]["message"] = f"planned 40 samples ... [{HELD_FAILED} max_iterations: ...]"
    rows[3]["message"] = f"planned 40 samples ... [{HELD_SKIPPED}: 0.2 s of the budget left]"
    rows[4]["message"] = "planned 40 samples in 12 iterations"
    rows[1]["between"]["position_error_max_m"] = 3e-3
    rows[1]["diagnostics"] = [{"kind": "reference_corner"}]
    s = summarise_fidelity(rows)
    assert s["between_second_plan"] == {"adopted": ["a"], "refused_singularity": ["b"],
                                        "failed": ["c"], "skipped": ["d"]}
    assert s["between_beyond_2x_cases"] == ["b"] and s["between_beyond_2x_corners_named"] == 1


def test_a_real_planners_note_is_read_as_what_auto_did() -> None:
    from solver.solve import Planner
    from solver.trajectories import SEED_TRAJECTORIES

    t, p, o = SEED_TRAJECTORIES["triangle"]()
    r = Planner().plan(PlanningProblem(t, p, o, cyclic=True,
                                       tracking=Tracking(between_samples="auto")))
    row = {**_fidelity_row("tri", 7.6, True, 0.5, False), "message": r.message}
    assert summarise_fidelity([row])["between_second_plan"]["adopted"] == ["tri"]


def test_a_planned_case_reports_its_between_sample_errors_and_singularity_margins() -> None:
    case = generate_case(7, kind="wall_ellipse", n_samples=40, duration_s=10.0)
    row = run_case(case, max_solve_time_s=20.0)
    assert row["solved"], row.get("failure_reason")
    b, s = row["between"], row["singularity"]
    assert b["position_error_max_m"] >= row["max_position_error_m"] - 1e-12
    assert 0.0 <= s["wrist_margin_min"] <= 1.0 and 0.0 <= s["elbow_margin_min"] <= 1.0


def test_a_planned_case_reports_what_the_robot_executes_in_the_controllers_and_in_physics(
        ) -> None:
    case = generate_case(7, kind="wall_ellipse", n_samples=40, duration_s=10.0)
    row = run_case(case, max_solve_time_s=20.0, replay=Replay.PHYSICS)
    assert row["solved"], row.get("failure_reason")
    ex = row["executed"]
    assert ex["base_commands_source"] == "stream"
    # the points replay the plan's motion exactly: what the ramped base adds is small
    planned = row["between"]["position_error_max_m"]
    assert planned - 1e-6 <= ex["position_error_max_m"] <= planned + 1e-3
    assert abs(ex["physics"]["position_error_max_m"] - ex["position_error_max_m"]) < 1e-4
    assert 0.05 < ex["physics"]["torque_to_rating_max"] < 1.0  # the shoulder holds the arm
    within = {**row, "case_id": "w", "executed": {**ex, "position_error_max_m": 1.5e-3}}
    other = {**row, "case_id": "x", "executed": {**ex, "position_error_max_m": 3e-3}}
    broken = {**row, "case_id": "y", "executed": {"error": "ValueError: ..."}}
    s = summarise_fidelity([within, other, broken])
    assert s["executed_evaluated"] == 2 and s["executed_within_2x_tolerance"] == 1
    assert s["executed_beyond_2x_cases"] == ["x"] and s["replay_errors"] == ["y"]
    assert s["physics_evaluated"] == 2 and s["physics_over_rating_cases"] == []
