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

from evaluation.generate import (
    ACROSS_RANGE_M,
    DURATION_RANGE_S,
    FLOOR_HEIGHTS_M,
    HELIX_HEIGHTS_M,
    REACHABLE_KINDS,
    SAMPLES_RANGE,
    TOOL_ACCEL_RANGE,
    TOOL_SPEED_RANGE,
    UNREACHABLE_KINDS,
    WALL_HEIGHTS_M,
    Case,
    generate_case,
    generate_cases,
)
from evaluation.recheck import plan_violations, world_ee
from solver import OrientationMode, ProblemError, Status, Tracking, plan

SMALL = settings(max_examples=14, deadline=None, derandomize=True, database=None,
                 suppress_health_check=[HealthCheck.too_slow])


def _assert_plan_or_typed_failure(problem, r) -> None:
    assert isinstance(r.status, Status)
    if r.success:
        assert r.status in (Status.SOLVED, Status.SOLVED_ACCEPTABLE)
        assert plan_violations(problem, r) == []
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
        lo, hi = {"wall": WALL_HEIGHTS_M, "floor": FLOOR_HEIGHTS_M}.get(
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
